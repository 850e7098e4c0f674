"""README.md and docs/*.md: links that resolve, a README that stays a front page with every figure tied to its
JSON, docs that open with an example, and the command blocks marked ``<!-- ci -->`` run as written."""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
README = REPO / "README.md"
PAGES = [README, *sorted((REPO / "docs").glob("*.md"))]
MARK = "<!-- ci -->"
"""The line before a fenced block that CI runs (cheap: seconds to a minute on the 2-core CPU)."""
FENCE = re.compile(r"^```(\w*)\n(.*?)^```$", re.MULTILINE | re.DOTALL)
LINK = re.compile(r"\]\(([^)\s]+)\)|<img src=\"([^\"]+)\"")


def slug(heading: str) -> str:
    """GitHub's anchor of a Markdown heading."""
    text = re.sub(r"[^\w\- ]", "", heading.strip().lower())
    return text.replace(" ", "-")


def anchors(page: Path) -> set[str]:
    text = FENCE.sub("", page.read_text())
    return {slug(line.lstrip("#")) for line in text.splitlines() if line.startswith("#")}


def links(page: Path) -> list[str]:
    return [a or b for a, b in LINK.findall(FENCE.sub("", page.read_text()))]


def ci_blocks() -> list[tuple[str, str, str]]:
    """(id, language, code) of every marked block."""
    found = []
    for page in PAGES:
        text = page.read_text()
        for match in FENCE.finditer(text):
            before = text[: match.start()].rstrip("\n").rsplit("\n", 1)[-1]
            if before == MARK:
                line = text[: match.start()].count("\n") + 1
                found.append((f"{page.relative_to(REPO)}:{line}", match.group(1), match.group(2)))
    return found


@pytest.mark.parametrize("page", PAGES, ids=lambda p: str(p.relative_to(REPO)))
def test_every_link_resolves(page: Path) -> None:
    for target in links(page):
        if re.match(r"[a-z]+:", target):
            continue  # https: and the like
        path, _, anchor = target.partition("#")
        file = (page.parent / path).resolve() if path else page
        assert file.exists(), f"{page.name}: {target} does not exist"
        if anchor and file.suffix == ".md":
            assert anchor in anchors(file), f"{page.name}: {target}: no such heading in {file.name}"


def test_the_readme_is_a_front_page_whose_figures_name_their_json() -> None:
    text = README.read_text()
    assert len(text.splitlines()) <= 150
    targets = links(README)
    images = [t for t in targets if t.endswith((".png", ".gif"))]
    assert images
    for image in images:  # each picture beside the JSON of the run that made it
        assert any(t.endswith(".json") and Path(t).parent == Path(image).parent for t in targets), image
    results = text.split("## Results", 1)[1].split("\n## ", 1)[0]
    rows = [line for line in results.splitlines() if line.startswith("| ") and "---" not in line]
    cells = [cell for row in rows if "](" in row for cell in row.strip("|").split("|")[1:]]
    assert cells and all(re.fullmatch(r" \[[^]]+\]\([^)]+\.json\) ", cell) for cell in cells), cells


@pytest.mark.parametrize("page", PAGES[1:], ids=lambda p: p.name)
def test_each_doc_opens_with_an_example(page: Path) -> None:
    text = page.read_text()
    first_section = text.find("\n## ")
    assert -1 < text.find("\n```") < first_section, f"{page.name}: no command or code block before its first section"


def test_the_marked_blocks_cover_every_doc() -> None:
    assert {name.split(":")[0] for name, _, _ in ci_blocks()} >= {f"docs/{p.name}" for p in PAGES[1:]}


@pytest.mark.slow
@pytest.mark.parametrize(("name", "language", "code"), ci_blocks(), ids=[b[0] for b in ci_blocks()])
def test_a_marked_block_runs(name: str, language: str, code: str, tmp_path: Path) -> None:
    """In a scratch folder that sees the repository's top-level folders (so runs/ lands there), with this
    interpreter's scripts first on PATH (jacta-plan, python)."""
    for entry in REPO.iterdir():
        if not entry.name.startswith(".") and entry.name != "runs":
            (tmp_path / entry.name).symlink_to(entry)
    env = {**os.environ, "PATH": os.pathsep.join([str(Path(sys.executable).parent), os.environ["PATH"]])}
    command = ["bash", "-eo", "pipefail", "-c", code] if language == "bash" else [sys.executable, "-c", code]
    assert language in ("bash", "python"), f"{name}: cannot run a {language!r} block"
    done = subprocess.run(command, cwd=tmp_path, env=env, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, f"{name}:\n{done.stdout[-3000:]}\n{done.stderr[-3000:]}"


def test_the_quick_start_figures_are_those_of_its_committed_run() -> None:
    """The README's quick-start plan is benchmarks/quickstart.sh's seed 0 (its run folder and output flags aside),
    and the progress the README quotes is that run's."""
    text = README.read_text()
    block = text.split("## Quick start", 1)[1].split("```bash\n", 1)[1].split("```", 1)[0]
    command = block.splitlines()[0].split("&& .venv/bin/", 1)[1].split()
    summary = json.loads((REPO / "benchmarks/results/quickstart/seed_0/summary.json").read_text())
    run_only = ("seed=0", "quiet=", "out=", "overwrite=")
    assert [w for w in summary["command"].split() if not w.startswith(run_only)] == command
    assert "trees " + ", ".join(f"{p:.3f}" for p in summary["progress"]) in " ".join(text.split())
