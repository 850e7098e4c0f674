"""The search trees: one preallocated TensorDict [n_trees, capacity + 1] and a node count per tree.

Column ``capacity`` is a scratch slot: masked-out appends are written there, so appending never
needs a host sync to compact indices. Node 0 of every tree is its root.
"""

from __future__ import annotations

from pathlib import Path

import torch
from tensordict import TensorDict

from jacta_warp.files import DataFileError, check_layout, load_tensordict, save_tensordict
from jacta_warp.planner.actions import ACTION_TYPES
from jacta_warp.task import Task


def node_fields(task: Task) -> dict[str, tuple[tuple[int, ...], torch.dtype]]:
    """Per-node entries: name -> (shape, dtype)."""
    nq, nv, nu, na, ns = task.nq, task.nv, task.nu, task.mj_model.na, task.n_sensors
    f32, i64 = torch.float32, torch.int64
    return {
        "qpos": ((nq,), f32),
        "qvel": ((nv,), f32),
        "act": ((na,), f32),
        "setpoint": ((nu,), f32),
        "action": ((nu,), f32),
        "direction": ((nu,), f32),
        "k": ((), i64),
        "action_type": ((), i64),
        "parent": ((), i64),
        "depth": ((), i64),
        "reward": ((), f32),
        "reward_distance": ((), f32),
        "reward_proximity": ((), f32),
        "reward_reachability": ((), f32),
        "task_distance": ((), f32),
        "sensor": ((ns,), f32),
        "jacobian": ((2 * nv, nu), f32),
        "dsensor": ((ns, nu), f32),
        "valid": ((), torch.bool),
    }


class Tree:
    """``data`` [n_trees, capacity + 1] of nodes and ``count`` [n_trees] nodes in use."""

    def __init__(self, data: TensorDict, count: torch.Tensor):
        self.data = data
        self.count = count

    @staticmethod
    def empty(task: Task, n_trees: int, capacity: int, device: torch.device) -> Tree:
        shape = (n_trees, capacity + 1)
        data = TensorDict(
            {name: torch.zeros(*shape, *s, dtype=dt, device=device) for name, (s, dt) in node_fields(task).items()},
            batch_size=list(shape),
            device=device,
        )
        data["parent"].fill_(-1)
        return Tree(data, torch.zeros(n_trees, dtype=torch.int64, device=device))

    @property
    def n_trees(self) -> int:
        return self.data.batch_size[0]

    @property
    def capacity(self) -> int:
        return self.data.batch_size[1] - 1

    def append(self, nodes: TensorDict, mask: torch.Tensor) -> torch.Tensor:
        """Append the masked entries of ``nodes`` [n_trees, S] to their trees, in slot order.

        Returns node indices [n_trees, S]; entries that were masked out or did not fit point at the
        scratch column ``capacity``.
        """
        offset = self.count[:, None] + torch.cumsum(mask.long(), dim=1) - 1
        fits = mask & (offset < self.capacity)
        index = torch.where(fits, offset, self.capacity)
        rows = torch.arange(self.n_trees, device=index.device)[:, None].expand_as(index)
        for key, value in nodes.items():
            self.data.get(key)[rows, index] = value
        self.count += fits.sum(dim=1)
        return index

    def gather(self, index: torch.Tensor) -> TensorDict:
        """Nodes at ``index`` [n_trees, S] -> TensorDict [n_trees, S]."""
        rows = torch.arange(self.n_trees, device=index.device)[:, None].expand_as(index)
        return self.data[rows, index]

    def in_use(self) -> torch.Tensor:
        """[n_trees, capacity + 1] bool: the column holds a node."""
        column = torch.arange(self.capacity + 1, device=self.count.device)
        return column[None, :] < self.count[:, None]

    def selectable_rewards(self) -> torch.Tensor:
        """Rewards [n_trees, capacity + 1], -inf where there is no valid node."""
        ok = self.in_use() & self.data["valid"]
        return torch.where(ok, self.data["reward"], -torch.inf)

    def path(self, tree: int, node: int) -> list[int]:
        """Node indices from the root to ``node`` in tree ``tree``."""
        parents = self.data["parent"][tree].tolist()
        path = [node]
        while parents[path[-1]] >= 0:
            path.append(parents[path[-1]])
        return path[::-1]

    def save(self, path: Path) -> None:
        """Memory-mapped copy under ``path`` (written to a temporary folder, then renamed)."""
        save_tensordict(TensorDict({"nodes": self.data, "count": self.count}, batch_size=[]), path)

    @staticmethod
    def load(path: Path, device: torch.device, task: Task | None = None) -> Tree:
        """A tree saved by ``save``, checked: node counts within the capacity, every parent an earlier node of
        its tree, and (given ``task``) every node field of the task's shape and dtype."""
        path = Path(path)
        saved = load_tensordict(path)
        if "nodes" not in saved.keys() or "count" not in saved.keys() or saved["nodes"].batch_size.numel() == 0:
            raise DataFileError(path, "not a saved search tree (expected nodes [n_trees, capacity + 1] and count)")
        nodes, count = saved["nodes"], saved["count"]
        n_trees, columns = nodes.batch_size[0], nodes.batch_size[-1]
        if nodes.batch_dims != 2 or count.shape != (n_trees,) or count.dtype != torch.int64:
            raise DataFileError(path, f"count {list(count.shape)} does not match nodes {list(nodes.batch_size)}")
        if task is not None:
            check_layout(nodes, {k: ((n_trees, columns, *s), dt) for k, (s, dt) in node_fields(task).items()}, path)
        _check_counts_and_parents(nodes["parent"], count, path)
        _check_node_values(nodes, count, path)
        return Tree(nodes.to(device), count.to(device))


def _check_counts_and_parents(parent: torch.Tensor, count: torch.Tensor, path: Path) -> None:
    """1 <= count <= capacity per tree; the root's parent is -1 and every other node's an earlier node."""
    capacity = parent.shape[1] - 1
    bad = torch.nonzero((count < 1) | (count > capacity)).flatten()
    if bad.numel():
        t = int(bad[0])
        raise DataFileError(path, f"tree {t} claims {int(count[t])} nodes, its capacity is {capacity}")
    column = torch.arange(capacity + 1)[None, :]
    child = (column >= 1) & (column < count[:, None])
    wrong = child & ((parent < 0) | (parent >= column))
    wrong[:, 0] = parent[:, 0] != -1
    if wrong.any():
        t, j = (int(i) for i in torch.nonzero(wrong)[0])
        raise DataFileError(path, f"tree {t} node {j}: parent {int(parent[t, j])} is not an earlier node of the tree")


_STATE_FIELDS = ("qpos", "qvel", "act", "setpoint", "action", "direction")
"""Node fields a search always stores finite (an invalid world's node holds its reset, finite state)."""


def _check_node_values(nodes: TensorDict, count: torch.Tensor, path: Path) -> None:
    """Every node in use has a finite state and action, a reward that is not NaN (sorting put a NaN reward first,
    so selection took that node for the best) and an action type of ``ACTION_TYPES``."""
    in_use = torch.arange(nodes.batch_size[1])[None, :] < count[:, None]
    for name in (*_STATE_FIELDS, "reward"):
        if name not in nodes.keys():
            continue
        value = nodes[name].flatten(2) if nodes[name].dim() > 2 else nodes[name][..., None]
        bad = in_use & (value.isnan().any(-1) if name == "reward" else ~value.isfinite().all(-1))
        if bad.any():
            t, j = (int(i) for i in torch.nonzero(bad)[0])
            what = "NaN" if name == "reward" else "not finite"
            raise DataFileError(path, f"tree {t} node {j}: {name} is {what}: not a saved search tree")
    if "action_type" in nodes.keys():
        kind = nodes["action_type"]
        bad = in_use & ((kind < 0) | (kind >= len(ACTION_TYPES)))
        if bad.any():
            t, j = (int(i) for i in torch.nonzero(bad)[0])
            raise DataFileError(path, f"tree {t} node {j}: action_type {int(kind[t, j])} is none of the four")
