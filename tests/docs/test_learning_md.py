"""docs/learning.md: the code of "Using the pieces in your own TorchRL script" runs as written, at tiny sizes."""

from __future__ import annotations

import re
import warnings
from pathlib import Path

import torch
from conftest import box_push_demos

from jacta_rl import threads
from jacta_warp.planner.demos import save_demos

LEARNING = Path(__file__).parents[2] / "docs" / "learning.md"
SECTION = "## Using the pieces in your own TorchRL script"
SIZES = 'DEMOS, ITERATIONS, UPDATES, BATCH = "runs/plan/bp/demos", 400, 40, 256'


def own_script_block() -> str:
    """The first python code block after ``SECTION`` in docs/learning.md."""
    text = LEARNING.read_text()
    assert SECTION in text, f"docs/learning.md has no section {SECTION!r}"
    block = re.search(r"```python\n(.*?)```", text[text.index(SECTION) :], re.DOTALL)
    assert block is not None, "the section has no python code block"
    return block.group(1)


def test_the_own_torchrl_script_of_the_docs_runs(tmp_path: Path, monkeypatch, capsys) -> None:
    task, demos = box_push_demos()
    save_demos(demos, tmp_path / "demos", task)
    code = own_script_block()
    assert SIZES in code, "the test shrinks the sizes on this line"
    code = code.replace(SIZES, f'DEMOS, ITERATIONS, UPDATES, BATCH = "{tmp_path / "demos"}", 2, 2, 16')
    monkeypatch.setattr(threads, "_state", {"chosen": False, "warned": False})  # as in a fresh process
    before = torch.get_num_threads()
    try:
        torch.set_num_threads(2)
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            namespace: dict = {"__name__": "learning_md"}
            exec(compile(code, str(LEARNING), "exec"), namespace)  # the docs' own code
        assert torch.get_num_threads() == 1
    finally:
        torch.set_num_threads(before)
    assert not [w for w in caught if "intra-op threads" in str(w.message)]
    assert namespace["iteration"] == 1, "two iterations"
    real = int(demos["mask"].sum(1).clamp_max(task.horizon).max())
    assert 0 < namespace["demos"].demo_transitions <= 2 * real
    last = capsys.readouterr().out.splitlines()[-1]  # TorchRL logs to stdout too
    assert re.fullmatch(r"success \d\.\d\d; \d+ real demo transitions of 2 demo episodes", last), last
    assert 0.0 <= namespace["success"] <= 1.0
