"""Summarise scaling-benchmark JSON files into a Markdown table of the headline ratios.

    python benchmarks/benchmark_report.py --gpu benchmarks/results/scaling_cuda_20261214.json \\
        --gpu-jacobian benchmarks/results/scaling_cuda_jacobian_20261214.json \\
        --cpu benchmarks/results/scaling_cpu_20261214.json --planner benchmarks/results/planner_cpu \\
        --cpu-backends benchmarks/results/scaling_cpu_backends_20261215.json \\
        benchmarks/results/scaling_cpu_robot_backends_20261221.json --out benchmarks/results/REPORT.md

GPU figures and the CPU baseline come from different machines (the GPU host and the 2-core
development machine); each JSON names its device, date and command, and the report repeats them.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from jacta_warp.files import write_text

RENAMED = {
    "box_push": "box_push_friction",
    "box_push_2d": "box_push_2d_friction",
    "planar_hand": "planar_hand_flip",
    "floating_hand": "floating_hand_quarter_turn",
}
"""Tasks renamed on 2026-12-18 (03:00 UTC), when the paper's definitions took the plain names."""
RENAME_DATE = "2026-12-18T03:00"


def relabel(value, dated: str):
    """``value`` with every ``"task"`` entry of a measurement dated before ``RENAME_DATE`` given its current name."""
    if isinstance(value, dict):
        return {
            k: RENAMED.get(v, v) if k == "task" and dated < RENAME_DATE else relabel(v, dated) for k, v in value.items()
        }
    if isinstance(value, list):
        return [relabel(v, dated) for v in value]
    return value


def load(path: str | None) -> dict | None:
    """A benchmark JSON, its task names as they are called today."""
    if not path:
        return None
    data = json.loads(Path(path).read_text())
    return relabel(data, data["date"])


def source_line(name: str, data: dict) -> str:
    return f"- {name}: {data['device_name']} ({data['device']}), {data['date']}, `{data['command']}`"


def sim_table(gpu: dict, cpu: dict | None, lines: list[str]) -> None:
    rows = gpu["sections"]["sim"]["rows"]
    lines += [
        "## Rollout throughput (GPU) and its cost over raw `mjw.step`",
        "",
        "| task | worlds | action steps/s | physics steps/s | raw mjw.step steps/s | rollout / raw | GPU bytes/world |",
        "| --- | ---: | ---: | ---: | ---: | ---: | ---: |",
    ]
    for r in rows:
        if r["nworld"] in (1024, 32768, 65536):
            lines.append(
                f"| {r['task']} | {r['nworld']} | {r['rollout_action_steps_per_s']:.3g} | "
                f"{r['rollout_physics_steps_per_s']:.3g} | {r['raw_physics_steps_per_s']:.3g} | "
                f"{r['rollout_over_raw']:.2f} | {r['memory_bytes_per_world']:.0f} |"
            )
    lines += ["", "## GPU versus plain MuJoCo (`mujoco.rollout`, float64, all cores)", ""]
    lines += [
        "| task | best GPU action steps/s | plain MuJoCo, GPU host | plain MuJoCo, 2-core dev CPU | "
        "GPU / 2-core CPU | GPU / one dev core |",
        "| --- | ---: | ---: | ---: | ---: | ---: |",
    ]
    host = {b["task"]: b for b in gpu["sections"]["sim"]["mujoco_baseline"]}
    dev = {b["task"]: b for b in cpu["sections"]["sim"]["mujoco_baseline"]} if cpu else {}
    for task in dict.fromkeys(r["task"] for r in rows):
        best = max(r["rollout_action_steps_per_s"] for r in rows if r["task"] == task)
        h = host.get(task)
        d = dev.get(task)
        host_txt = f"{h['action_steps_per_s']:.3g} ({h['nthread']} thr)" if h else "-"
        dev_txt = f"{d['action_steps_per_s']:.3g} ({d['nthread']} thr)" if d else "-"
        ratio = f"{best / d['action_steps_per_s']:.0f}x" if d else "-"
        per_core = f"{best / d['action_steps_per_s_per_core']:.0f}x" if d else "-"
        lines.append(f"| {task} | {best:.3g} | {host_txt} | {dev_txt} | {ratio} | {per_core} |")
    lines.append("")


def jacobian_table(gpu_jac: dict, cpu: dict | None, lines: list[str]) -> None:
    section = gpu_jac["sections"]["jacobian"]
    dev_ref = {r["task"]: r for r in cpu["sections"]["jacobian"]["reference"]} if cpu else {}
    host_ref = {r["task"]: r for r in section["reference"]}
    errors = {r["task"]: r for r in section["approximation_error"]}
    lines += [
        "## Exact action-step Jacobians (GPU) versus the reference's one-step `mjd_transitionFD` (CPU)",
        "",
        "| task | scheme | nodes | GPU Jacobians/s | reference/s, dev CPU (1 thread) | reference/s, GPU host | "
        "GPU / dev reference | Σ AᵏB error (median, p90) |",
        "| --- | --- | ---: | ---: | ---: | ---: | ---: | --- |",
    ]
    for task in dict.fromkeys(r["task"] for r in section["rows"]):
        for scheme in ("forward", "centred"):
            sub = [r for r in section["rows"] if r["task"] == task and r.get("scheme", "forward") == scheme]
            if not sub:
                continue
            best = max(sub, key=lambda r: r["jacobians_per_s"])
            d, h, e = dev_ref.get(task), host_ref.get(task), errors.get(task)
            lines.append(
                f"| {task} | {scheme} | {best['nodes']} | {best['jacobians_per_s']:.3g} | "
                f"{d['jacobians_per_s']:.3g} | {h['jacobians_per_s']:.3g} | "
                f"{best['jacobians_per_s'] / d['jacobians_per_s']:.0f}x | "
                f"{e['median_relative_error']:.2g}, {e.get('p90_relative_error', float('nan')):.2g} |"
                if d
                else f"| {task} | {scheme} | {best['nodes']} | {best['jacobians_per_s']:.3g} | - | "
                f"{h['jacobians_per_s']:.3g} | - | - |"
            )
    lines.append("")


def backend_table(data: dict, lines: list[str]) -> None:
    """The two CPU backends side by side (one run): the largest batch of the sim and jacobian sections,
    every planner configuration."""
    lines += [
        "## CPU simulator backends: mujoco (`mujoco.rollout`, float64) over warp (MuJoCo Warp on the CPU), "
        f"one run ({data['date'][:10]})",
        "",
    ]
    if "load_average_at_start" in data:
        start, end = data["load_average_at_start"][0], data["load_average_at_end"][0]
        lines += [
            f"Load average (1 min) {start:.1f} at the start, {end:.1f} at the end: other processes shared the CPU.",
            "",
        ]
    lines += [
        "| section | task | configuration | warp | mujoco | mujoco / warp |",
        "| --- | --- | --- | ---: | ---: | ---: |",
    ]
    sizes = {"sim": ("nworld",), "jacobian": ("scheme", "nodes"), "planner": ("slots",)}
    units = {"sim": "physics steps/s", "jacobian": "Jacobians/s", "planner": "node expansions/s"}
    for section, keys in sizes.items():
        part = data["sections"].get(section)
        if not part:
            continue
        ratios = part["backend_ratio"]
        if section != "planner":  # the largest batch per task (and scheme)
            largest = {}
            for r in ratios:
                group = (r["task"], *(r[k] for k in keys[:-1]))
                if group not in largest or r[keys[-1]] > largest[group][keys[-1]]:
                    largest[group] = r
            ratios = list(largest.values())
        for r in ratios:
            where = {k: r[k] for k in keys}
            row = [x for x in part["rows"] if x["task"] == r["task"] and all(x.get(k) == v for k, v in where.items())]
            value = {x["backend"]: x[r["metric"]] for x in row}
            config = ", ".join(f"{k} {v}" for k, v in where.items())
            lines.append(
                f"| {section} ({units[section]}) | {r['task']} | {config} | {value['warp']:.3g} | "
                f"{value['mujoco']:.3g} | {r['mujoco_over_warp']:.2f}x |"
            )
    lines.append("")


def planner_table(folder: Path, lines: list[str]) -> None:
    """Search progress of every ``<folder>/<task>/summary.json`` (one jacta-plan run of 5 trees each)."""
    lines += [
        f"## Planner search progress ({folder})",
        "",
        "| task | device | trees | nodes per tree | search s | median progress | solution at | trees with one | "
        "s to solution, per tree |",
        "| --- | --- | ---: | ---: | ---: | ---: | ---: | ---: | --- |",
    ]
    for path in sorted(folder.glob("*/summary.json")):
        run = json.loads(path.read_text())
        run = relabel(run, run["date"])
        reached = [t["seconds"] for t in run["time_to_solution"] if t is not None]
        seconds = ", ".join("-" if r is None else f"{r['seconds']:.0f}" for r in run["time_to_solution"])
        lines.append(
            f"| {run['task']} | {run['device']} | {len(run['progress'])} | {max(run['nodes'])} | "
            f"{run['search_seconds']:.0f} | {run['median_progress']:.3f} | {run['solution_progress']:.3g} | "
            f"{len(reached)} of {len(run['progress'])} | {seconds} |"
        )
    lines.append("")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--gpu", required=True, help="JSON with the sim section, from the GPU")
    parser.add_argument("--gpu-jacobian", help="JSON with the jacobian section, from the GPU (default: --gpu)")
    parser.add_argument("--cpu", help="JSON from the development CPU (plain-MuJoCo baseline)")
    parser.add_argument("--planner", help="folder of jacta-plan run summaries (<task>/summary.json)")
    parser.add_argument(
        "--cpu-backends", nargs="+", default=[], help="JSONs of CPU runs with both backends (--backends warp,mujoco)"
    )
    parser.add_argument("--out", required=True)
    args = parser.parse_args()
    gpu, cpu = load(args.gpu), load(args.cpu)
    gpu_jac = load(args.gpu_jacobian) or gpu
    lines = ["# Scaling benchmark summary", "", "Sources:"]
    lines.append(source_line("GPU sim", gpu))
    if gpu_jac is not gpu:
        lines.append(source_line("GPU jacobian", gpu_jac))
    if cpu:
        lines.append(source_line("CPU", cpu))
    backends = [load(path) for path in args.cpu_backends]
    for run in backends:
        lines.append(source_line("CPU backends", run))
    lines += [
        "",
        f"Task names are today's: measurements dated before {RENAME_DATE} UTC ran the tasks then called "
        + ", ".join(f"{old} (now {new})" for old, new in RENAMED.items())
        + "; the plain names now hold the paper's definitions (docs/task_format.md, The tasks' definitions).",
        "",
    ]
    if "sim" in gpu["sections"]:
        sim_table(gpu, cpu, lines)
    if "jacobian" in gpu_jac["sections"]:
        jacobian_table(gpu_jac, cpu, lines)
    for run in backends:
        backend_table(run, lines)
    if args.planner:
        planner_table(Path(args.planner), lines)
    write_text(Path(args.out), "\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
