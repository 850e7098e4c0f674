"""The critic's values along planner demonstrations, by steps before each demo's end (``jacta_rl.value_front``).

Shows how far back from the goal a jacta-train critic has learnt values: each ``--run LABEL=PATH`` (a run
folder or a checkpoint file; copies of one run's checkpoint at several epochs show the front moving) is
evaluated on the demo transitions of ``--demos`` (default: the first run's ``demos``).

    python tools/value_along_demos.py --run "epoch 8=/tmp/ck8.pt" --run "epoch 11=runs/learning/box_push/demos_s0" \\
        --every 5 --out benchmarks/results/learning/box_push_value_front
writes ``<out>.json`` (per run: the table of ``value_along_demos``) and ``<out>.png`` (median Q of the demo
action against the optimal return, over steps before the goal) and prints the table.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import torch
from learning_report import labelled_path

from jacta_rl.buffers import load_demo_transitions
from jacta_rl.networks import make_actor_critic
from jacta_rl.train import CHECKPOINT_VERSION, READABLE_VERSIONS, checkpoint_activation, read_checkpoint
from jacta_rl.value_front import value_along_demos
from jacta_warp.files import save_figure, write_json
from jacta_warp.task import load_task


def load_critic(path: Path) -> tuple[torch.nn.Module, dict]:
    """The critic module of a jacta-train checkpoint (or run folder), eval mode, and the checkpoint's
    ``task`` metadata and ``config``."""
    checkpoint = path / "checkpoint.pt" if path.is_dir() else path
    state = read_checkpoint(checkpoint)
    if not isinstance(state, dict) or state.get("version") not in READABLE_VERSIONS or "critic" not in state:
        raise SystemExit(f"{checkpoint}: not a jacta-train checkpoint of version {CHECKPOINT_VERSION}")
    meta = state["task"]
    try:
        activation = checkpoint_activation(state, checkpoint)
    except ValueError as err:
        raise SystemExit(str(err)) from err
    _, critic = make_actor_critic(int(meta["nq"]) + int(meta["nv"]), len(meta["robot_joints"]), activation=activation)
    try:
        critic.load_state_dict(state["critic"])
    except RuntimeError as err:
        raise SystemExit(f"{checkpoint}: critic weights do not fit task {meta['task']}: {err}") from err
    return critic.module.eval(), {"task": meta["task"], "config": state["config"], "epoch": state.get("epoch")}


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--run", action="append", required=True, metavar="LABEL=PATH")
    parser.add_argument("--demos", type=Path, help="demo folder (default: the first run's config.demos)")
    parser.add_argument("--every", type=int, default=1, help="print every N-th row of steps before the end")
    parser.add_argument("--out", type=Path, help="write <out>.json and <out>.png")
    args = parser.parse_args(argv)
    runs = [(label, *load_critic(path)) for label, path in (labelled_path(item, "PATH") for item in args.run)]
    tasks = {info["task"] for _, _, info in runs}
    if len(tasks) != 1:
        parser.error(f"the runs are of different tasks: {sorted(tasks)}")
    task = load_task(tasks.pop())
    demos = args.demos or runs[0][2]["config"].get("demos")
    if not demos:
        parser.error("the first run has no demos in its config: give --demos")
    transitions = load_demo_transitions(Path(demos), task)
    results = {}
    for label, critic, info in runs:
        table = value_along_demos(critic, transitions, float(info["config"]["gamma"]))
        results[label] = {"epoch": info["epoch"], **table}
        print(
            f"{label} (epoch {info['epoch']}): steps before end, transitions, median Q(demo action), "
            "median Q spread over probe actions, optimal return"
        )
        for i in range(0, len(table["steps_to_end"]), max(args.every, 1)):
            row = [table[key][i] for key in ("steps_to_end", "count", "q_demo", "q_spread", "optimal")]
            print("  {:4d} {:5d} {:8.2f} {:7.2f} {:8.2f}".format(*row))
    if args.out:
        write_json(args.out.with_suffix(".json"), {"task": task.name, "demos": str(demos), "runs": results})
        fig, ax = plt.subplots(figsize=(6.4, 4.0))
        for label, table in results.items():
            ax.plot(table["steps_to_end"], table["q_demo"], label=label)
        first = next(iter(results.values()))
        ax.plot(first["steps_to_end"], first["optimal"], "k--", label="optimal return")
        ax.set_xlabel("steps before the demo's end")
        ax.set_ylabel("median Q(s, a_demo, g)")
        ax.set_title(f"{task.name}: critic values along the demos")
        ax.legend()
        save_figure(fig, args.out.with_suffix(".png"))
        plt.close(fig)


if __name__ == "__main__":
    main()
