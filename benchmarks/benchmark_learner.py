"""Learner speed: one DDPG update, one cycle's collection and one paper-recipe epoch per update mode, beside an update
of the same networks in plain PyTorch (the floor), all in one run.

Every configuration runs in a fresh process that builds jacta-train's ``Trainer`` at the paper's recipe (configs/
train.yaml: 2 rollouts x 75 steps and 40 updates of batch 256 per cycle, 50 cycles per epoch, 10 evaluation
episodes), collects ``--warmup`` cycles into the replay buffer (timing each collection), then times ``--repeats``
calls of ``Trainer.update`` (a cycle's 40 updates, synchronised), each followed by 40 updates of the floor in the
same process (so that the ratio of the two sees the same load), and trains one whole epoch (collection, updates,
evaluation and checkpoint: what a user waits for; also its CPU time, which a loaded machine inflates less). The
floor is a plain PyTorch DDPG update of the same sizes: two 4 x 256 tanh MLPs with target copies, torch's default
Adam, the critic's TD(0) loss and the actor's -Q + action penalty on a fixed random batch; on CUDA also that update
captured as one CUDA graph (capturable Adam). Each
configuration runs ``--rounds`` times, interleaved with the others; rows hold the medians and every round's values.

``--baseline-tree DIR`` runs the same measurement once more on the code checked out in DIR (its default
configuration), e.g. the commit before the fast learner: ``git worktree add --detach /tmp/base 0a18214``. Results
go to ``<out>/learner_<device>_<date>.json`` with per-configuration medians and the ratios the acceptance reads:
the default mode's update over the plain floor, and its epoch over eager's and over the baseline's.

    python benchmarks/benchmark_learner.py --device cpu --baseline-tree /tmp/base
    python benchmarks/benchmark_learner.py --device cuda --modes eager,fused,graph --env-devices auto,cuda
"""

from __future__ import annotations

import argparse
import datetime as dt
import json
import os
import shlex
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def _sync(device) -> None:
    import torch

    if device.type == "cuda":
        torch.cuda.synchronize(device)


def child_trainer(args: argparse.Namespace) -> dict:
    """One configuration of jacta-train, in this process (which may import another checkout's jacta_rl)."""
    import torch

    from jacta_rl.train import TrainConfig, Trainer

    keys = {"device": args.device, "epochs": 1, "seed": 0, **({"cycles": args.cycles} if args.cycles else {})}
    if args.mode != "baseline":  # the baseline's TrainConfig may predate these keys
        keys.update(update_mode=args.mode, env_device=args.env_device)
    with tempfile.TemporaryDirectory() as out:
        trainer = Trainer(args.task, TrainConfig(**keys), Path(out))
        device = trainer.device
        collect = []
        for _ in range(args.warmup):
            start = time.perf_counter()
            episodes = trainer.collect(0.0).reshape(-1)
            _sync(device)
            collect.append(time.perf_counter() - start)
            trainer.normalizer.update(torch.cat((episodes["observation"], episodes["goal"]), -1))
            trainer.buffer.extend(episodes)
        updates = trainer.config.updates
        plain = plain_update(args.task, device)
        for _ in range(2):  # warms the autograd paths (graph: the warm-up cycle, then the capture)
            trainer.update()
            timed_ms(plain, device, 5)
        update, floor = [], []
        for _ in range(args.repeats):  # alternately, so that a change of load falls on both
            update.append(timed_ms(trainer.update, device, 1) / updates)
            floor.append(timed_ms(plain, device, updates))
        floor_graph = None
        if device.type == "cuda":
            replay = captured(plain_update(args.task, device, capturable=True), device)
            floor_graph = statistics.median(timed_ms(replay, device, updates) for _ in range(args.repeats))
        start, start_cpu = time.perf_counter(), time.process_time()
        trainer.train(progress_bar=False)
        _sync(device)
        epoch, epoch_cpu = time.perf_counter() - start, time.process_time() - start_cpu
        return {
            "mode": args.mode,
            "resolved_mode": getattr(trainer, "update_mode", "eager (before update modes)"),
            "env_device": str(getattr(trainer, "env_device", trainer.device)),
            "backend": trainer.env.sim.backend,
            "torch_threads": torch.get_num_threads(),
            "update_ms": statistics.median(update),
            "update_ms_all": update,
            "plain_update_ms": statistics.median(floor),
            "plain_update_ms_all": floor,
            "plain_graph_update_ms": floor_graph,
            "update_over_plain": statistics.median(u / f for u, f in zip(update, floor, strict=True)),
            "collect_ms": 1e3 * statistics.median(collect[1:] or collect),
            "collect_ms_all": [1e3 * t for t in collect],
            "epoch_s": epoch,
            "epoch_cpu_s": epoch_cpu,
            "cycles_per_epoch": trainer.config.cycles,
            "updates_per_cycle": updates,
        }


def plain_update(task_name: str, device, capturable: bool = False):
    """One plain PyTorch DDPG update of jacta-train's sizes on a fixed random batch of 256 (a closure): two 4 x 256
    tanh MLPs with target copies, torch's default Adam (capturable: for a CUDA graph)."""
    import copy

    import torch
    from torch import nn

    from jacta_warp.task import load_task

    task = load_task(task_name)
    state, nu, batch = task.nq + task.nv, task.nu, 256

    def mlp(n_in: int, n_out: int) -> nn.Sequential:
        layers: list[nn.Module] = []
        for i in range(4):
            layers += [nn.Linear(n_in if i == 0 else 256, 256), nn.Tanh()]
        return nn.Sequential(*layers, nn.Linear(256, n_out)).to(device)

    generator = torch.Generator(device).manual_seed(0)
    actor, critic = mlp(2 * state, nu), mlp(2 * state + nu, 1)
    actor_target, critic_target = copy.deepcopy(actor), copy.deepcopy(critic)
    kwargs = {"capturable": True} if capturable else {}
    actor_optim = torch.optim.Adam(actor.parameters(), lr=1e-3, **kwargs)
    critic_optim = torch.optim.Adam(critic.parameters(), lr=1e-3, **kwargs)

    def data(*shape: int):
        return torch.rand(*shape, device=device, generator=generator) * 2 - 1

    x, x_next, a = data(batch, 2 * state), data(batch, 2 * state), data(batch, nu)
    r, done = -(data(batch, 1) > 0).float(), torch.zeros(batch, 1, device=device)
    critic_params, actor_params = list(critic.parameters()), list(actor.parameters())

    def step() -> None:
        with torch.no_grad():
            q_next = critic_target(torch.cat((x_next, torch.tanh(actor_target(x_next))), -1))
            target = (r + 0.98 * (1 - done) * q_next).clamp(-50.0, 0.0)
        loss_value = (critic(torch.cat((x, a), -1)) - target).pow(2).mean()
        action = torch.tanh(actor(x))
        loss_actor = -critic(torch.cat((x, action), -1)).mean() + action.pow(2).mean()
        actor_optim.zero_grad(set_to_none=False)
        critic_optim.zero_grad(set_to_none=False)
        loss_value.backward(inputs=critic_params)
        loss_actor.backward(inputs=actor_params)
        actor_optim.step()
        critic_optim.step()

    return step


def captured(step, device):
    """``step`` captured as one CUDA graph (after three warm-up calls on the capture's stream); its replay."""
    import torch

    stream = torch.cuda.Stream(device)
    stream.wait_stream(torch.cuda.current_stream(device))
    with torch.cuda.stream(stream):
        for _ in range(3):
            step()
    torch.cuda.current_stream(device).wait_stream(stream)
    graph = torch.cuda.CUDAGraph()
    with torch.cuda.graph(graph, stream=stream):
        step()
    return graph.replay


def timed_ms(fn, device, calls: int) -> float:
    """Milliseconds per call of ``calls`` synchronised calls of ``fn``."""
    _sync(device)
    start = time.perf_counter()
    for _ in range(calls):
        fn()
    _sync(device)
    return 1e3 * (time.perf_counter() - start) / calls


def run_child(args: argparse.Namespace, mode: str, env_device: str, tree: Path | None = None) -> dict:
    """One configuration in a fresh process; ``tree``: a checkout whose jacta_rl and jacta_warp it imports."""
    command = [sys.executable, str(Path(__file__).resolve()), "--child", f"--mode={mode}", f"--task={args.task}"]
    command += [f"--device={args.device}", f"--env-device={env_device}", f"--warmup={args.warmup}"]
    command += [f"--repeats={args.repeats}", *([f"--cycles={args.cycles}"] if args.cycles else [])]
    env = dict(os.environ)
    if tree is not None:
        env["PYTHONPATH"] = os.pathsep.join([str(tree), env.get("PYTHONPATH", "")])
    done = subprocess.run(command, env=env, cwd=tree or ROOT, capture_output=True, text=True, timeout=args.timeout)
    if done.returncode != 0:
        tail = "\n".join(done.stderr.strip().splitlines()[-5:])
        raise RuntimeError(f"{mode} (env {env_device}) failed with exit code {done.returncode}:\n{tail}")
    row = json.loads(done.stdout.strip().splitlines()[-1])
    if tree is not None:
        row["tree"] = str(tree)
    return row


def merged(rounds: list[dict]) -> dict:
    """One configuration's rows of every round as one row: medians, and each round's values under ``*_rounds``."""
    row = dict(rounds[-1])
    for key in ("update_ms", "plain_update_ms", "update_over_plain", "collect_ms", "epoch_s", "epoch_cpu_s"):
        values = [r[key] for r in rounds]
        row[key], row[f"{key}_rounds"] = statistics.median(values), values
    return row


def summary(rows: list[dict], device: str) -> dict:
    """The ratios the acceptance reads, from rows measured in this run."""
    by_name = {r["name"]: r for r in rows}
    default, eager, baseline = by_name.get("auto/auto"), by_name.get("eager/auto"), by_name.get("baseline")
    out = {"device": device}
    if default:
        out["default_mode"] = default["resolved_mode"]
        out["default_update_ms"] = default["update_ms"]
        out["default_update_over_plain"] = default["update_over_plain"]
        if default.get("plain_graph_update_ms"):
            out["default_update_over_plain_graph"] = default["update_ms"] / default["plain_graph_update_ms"]
        out["default_epoch_s"] = default["epoch_s"]
        if eager:
            out["default_epoch_over_eager"] = default["epoch_s"] / eager["epoch_s"]
        if baseline:
            out["default_epoch_over_baseline"] = default["epoch_s"] / baseline["epoch_s"]
            out["default_epoch_cpu_over_baseline"] = default["epoch_cpu_s"] / baseline["epoch_cpu_s"]
            out["default_update_over_baseline"] = default["update_ms"] / baseline["update_ms"]
    return out


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--device", default="cpu")
    parser.add_argument("--task", default="box_push_friction")
    parser.add_argument("--modes", default="auto,eager,fused", help="update modes (jacta_rl.update), comma separated")
    parser.add_argument("--env-devices", default="auto", help="env_device values, comma separated")
    parser.add_argument("--baseline-tree", type=Path, default=None, help="a checkout to measure at its defaults")
    parser.add_argument("--warmup", type=int, default=4, help="cycles collected (and timed) before the updates")
    parser.add_argument("--repeats", type=int, default=5, help="timed update cycles per process")
    parser.add_argument("--rounds", type=int, default=2, help="processes per configuration, interleaved")
    parser.add_argument("--cycles", type=int, default=None, help="cycles of the timed epoch (default: the recipe's)")
    parser.add_argument("--timeout", type=float, default=900.0, help="seconds per configuration")
    parser.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "results")
    parser.add_argument("--tag", default=None, help="file name tag (default: the device type)")
    parser.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    parser.add_argument("--mode", default="auto", help=argparse.SUPPRESS)
    parser.add_argument("--env-device", default="auto", help=argparse.SUPPRESS)
    return parser.parse_args(argv)


def measure(args: argparse.Namespace) -> dict:
    """Every configuration of ``args`` (``parse_args``), ``--rounds`` times interleaved: rows and the summary."""
    import torch

    from jacta_warp.provenance import device_name

    configs = [(f"{m}/{e}", m, e, None) for m in args.modes.split(",") for e in args.env_devices.split(",")]
    if args.baseline_tree is not None:
        configs.append(("baseline", "baseline", "auto", Path(args.baseline_tree).resolve()))
    measured: dict[str, list[dict]] = {name: [] for name, *_ in configs}
    for round_ in range(args.rounds):  # every configuration once per round: a change of load falls on all
        for name, mode, env_device, tree in configs:
            row = run_child(args, mode, env_device, tree)
            measured[name].append({**row, "name": name, "env_device_requested": env_device})
            brief = {k: v for k, v in row.items() if not k.endswith("_all")}
            print(f"round {round_ + 1} {name}: {json.dumps(brief)}", flush=True)
    rows = [merged(rounds) for rounds in measured.values()]
    return {
        "task": args.task,
        "recipe": "configs/train.yaml (paper Table 3): cycles of 2 x 75-step rollouts + 40 updates of 256",
        "cycles": args.cycles or 50,
        "rows": rows,
        "summary": summary(rows, device_name(torch.device(args.device))),
    }


def plot(report: dict, path: Path) -> None:
    """Bars: one update (ms; the plain floor beside each) and one epoch (s) per configuration."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from jacta_warp.files import save_figure

    rows = report["rows"]
    names = [r["name"] for r in rows]
    fig, (left, right) = plt.subplots(1, 2, figsize=(11, 4))
    x = range(len(rows))
    left.bar([i - 0.2 for i in x], [r["update_ms"] for r in rows], 0.4, label="jacta-train update")
    left.bar([i + 0.2 for i in x], [r["plain_update_ms"] for r in rows], 0.4, label="plain PyTorch (same process)")
    graphs = [r.get("plain_graph_update_ms") for r in rows]
    if any(graphs):
        left.axhline(min(g for g in graphs if g), color="k", ls=":", label="plain PyTorch, one CUDA graph")
    times = [t for r in rows for t in (r["update_ms"], r["plain_update_ms"])]
    spread = max(times) / min(times) > 20  # CUDA: eager and one graph lie an order of magnitude apart
    scale = "log" if spread else "linear"
    left.set(ylabel="ms per DDPG update", yscale=scale, title=f"one update ({report['device']})")
    right.bar(list(x), [r["epoch_s"] for r in rows], 0.6)
    right.set(ylabel="s", title=f"one paper-recipe epoch, {report['cycles']} cycles")
    for ax in (left, right):
        ax.set_xticks(list(x), names, rotation=20)
    left.legend(fontsize=8)
    fig.tight_layout()
    save_figure(fig, path)


def main(argv: list[str] | None = None) -> dict | None:
    args = parse_args(argv)
    if args.child:
        print(json.dumps(child_trainer(args)))
        return None
    import torch

    from jacta_warp.files import write_json
    from jacta_warp.provenance import device_name, versions

    load_before = Path("/proc/loadavg").read_text().split()[:3]
    device = torch.device(args.device)
    report = {
        "benchmark": "learner speed (benchmarks/benchmark_learner.py)",
        "date": dt.datetime.now(dt.UTC).isoformat(timespec="seconds"),
        "command": shlex.join([Path(sys.executable).name, *sys.argv]),
        "device": device_name(device),
        "versions": versions(),
        "load_average_before": load_before,
        **measure(args),
        "load_average_after": Path("/proc/loadavg").read_text().split()[:3],
    }
    stamp = dt.datetime.now(dt.UTC).strftime("%Y%m%d")
    path = args.out / f"learner_{args.tag or device.type}_{stamp}.json"
    args.out.mkdir(parents=True, exist_ok=True)
    write_json(path, report)
    plot(report, path.with_suffix(".png"))
    print(json.dumps(report["summary"], indent=2))
    print(f"wrote {path} and .png")
    return report


if __name__ == "__main__":
    main()
