"""The preallocated search trees: append with a scratch column, gather, paths, rewards and save / load."""

from __future__ import annotations

from pathlib import Path

import torch
from conftest import cached_task
from tensordict import TensorDict

from jacta_warp.planner.tree import Tree, node_fields

CPU = torch.device("cpu")


def _nodes(n_trees: int, slots: int, tag: float) -> TensorDict:
    """Zero nodes [n_trees, slots] whose qpos[0] = tag + 10·tree + slot and reward = slot identify them."""
    task = cached_task("box_push")
    fields = {k: torch.zeros(n_trees, slots, *s, dtype=dt) for k, (s, dt) in node_fields(task).items()}
    ident = tag + 10.0 * torch.arange(n_trees)[:, None] + torch.arange(slots)[None, :]
    fields["qpos"][..., 0] = ident
    fields["reward"] = torch.arange(slots, dtype=torch.float32).expand(n_trees, -1).clone()
    fields["valid"][:] = True
    return TensorDict(fields, batch_size=[n_trees, slots])


def test_empty_tree() -> None:
    tree = Tree.empty(cached_task("box_push"), 3, 5, CPU)
    assert tree.n_trees == 3 and tree.capacity == 5
    assert tree.data.batch_size == torch.Size([3, 6])
    assert torch.equal(tree.count, torch.zeros(3, dtype=torch.int64))
    assert (tree.data["parent"] == -1).all()
    assert tree.data["qpos"].shape == (3, 6, 2) and tree.data["jacobian"].shape == (3, 6, 2 * 2, 1)


def test_append_in_slot_order_with_scratch_column() -> None:
    tree = Tree.empty(cached_task("box_push"), 2, 4, CPU)
    first = tree.append(_nodes(2, 3, 100.0), torch.tensor([[True, False, True], [True, True, True]]))
    assert first.tolist() == [[0, 4, 1], [0, 1, 2]]
    assert tree.count.tolist() == [2, 3]
    assert tree.data["qpos"][0, :2, 0].tolist() == [100.0, 102.0]
    assert tree.data["qpos"][1, :3, 0].tolist() == [110.0, 111.0, 112.0]
    assert tree.data["qpos"][0, 2:4, 0].tolist() == [0.0, 0.0]  # the masked-out slot went to the scratch column

    second = tree.append(_nodes(2, 3, 200.0), torch.tensor([[False, True, True], [True, True, False]]))
    assert second.tolist() == [[4, 2, 3], [3, 4, 4]]  # tree 1 overflows after one node
    assert tree.count.tolist() == [4, 4]
    assert tree.data["qpos"][0, :4, 0].tolist() == [100.0, 102.0, 201.0, 202.0]
    assert tree.data["qpos"][1, :4, 0].tolist() == [110.0, 111.0, 112.0, 210.0]

    full = tree.append(_nodes(2, 3, 300.0), torch.ones(2, 3, dtype=torch.bool))
    assert (full == 4).all()
    assert tree.count.tolist() == [4, 4]
    assert tree.data["qpos"][:, :4, 0].max() < 300.0


def test_gather() -> None:
    tree = Tree.empty(cached_task("box_push"), 2, 4, CPU)
    tree.append(_nodes(2, 4, 0.0), torch.ones(2, 4, dtype=torch.bool))
    got = tree.gather(torch.tensor([[3, 0, 3], [1, 2, 2]]))
    assert got.batch_size == torch.Size([2, 3])
    assert got["qpos"][..., 0].tolist() == [[3.0, 0.0, 3.0], [11.0, 12.0, 12.0]]
    assert got["reward"].tolist() == [[3.0, 0.0, 3.0], [1.0, 2.0, 2.0]]


def test_path_follows_parents_to_the_root() -> None:
    tree = Tree.empty(cached_task("box_push"), 2, 6, CPU)
    nodes = _nodes(2, 5, 0.0)
    nodes["parent"] = torch.tensor([[-1, 0, 1, 0, 2], [-1, 0, 0, 0, 3]])
    tree.append(nodes, torch.ones(2, 5, dtype=torch.bool))
    assert tree.path(0, 0) == [0]
    assert tree.path(0, 4) == [0, 1, 2, 4]
    assert tree.path(0, 3) == [0, 3]
    assert tree.path(1, 4) == [0, 3, 4]


def test_selectable_rewards_hide_unused_and_invalid_nodes() -> None:
    tree = Tree.empty(cached_task("box_push"), 2, 4, CPU)
    nodes = _nodes(2, 3, 0.0)
    nodes["reward"] = torch.tensor([[0.5, -2.0, 1.5], [3.0, 0.0, 0.0]])
    nodes["valid"] = torch.tensor([[True, False, True], [True, True, True]])
    tree.append(nodes, torch.tensor([[True, True, True], [True, False, False]]))
    inf = float("inf")
    assert tree.selectable_rewards().tolist() == [[0.5, -inf, 1.5, -inf, -inf], [3.0, -inf, -inf, -inf, -inf]]


def test_save_and_load_round_trip(tmp_path: Path) -> None:
    tree = Tree.empty(cached_task("box_push"), 3, 5, CPU)
    gen = torch.Generator().manual_seed(5)
    for key, value in tree.data.items():
        if value.dtype == torch.bool:
            value.copy_(torch.rand(value.shape, generator=gen) < 0.5)
        elif value.dtype == torch.int64:
            value.copy_(torch.randint(-1, 100, value.shape, generator=gen))
        else:
            value.copy_(torch.randn(value.shape, generator=gen))
        assert value.numel() == 0 or value.unique().numel() > 1, key  # act is empty when na = 0
    tree.count.copy_(torch.tensor([1, 3, 5]))
    tree.data["parent"][:, 0] = -1  # a consistent tree (Tree.load checks every parent is an earlier node)
    tree.data["parent"][:, 1:] = torch.arange(5).expand(3, -1)
    tree.data["action_type"].remainder_(4)  # one of the four action types (Tree.load checks it)
    target = tmp_path / "tree"
    tree.save(target)
    tree.save(target)  # overwriting an earlier save works too
    loaded = Tree.load(target, CPU)
    assert set(loaded.data.keys()) == set(node_fields(cached_task("box_push")))
    assert loaded.data.batch_size == tree.data.batch_size
    for key, value in tree.data.items():
        assert loaded.data[key].dtype == value.dtype and torch.equal(loaded.data[key], value), key
    assert torch.equal(loaded.count, tree.count)
    assert [p.name for p in tmp_path.iterdir()] == ["tree"]
    loaded.data["qpos"].add_(1.0)  # the loaded tree is a private copy, not a view of the files
    assert torch.equal(Tree.load(target, CPU).data["qpos"], tree.data["qpos"])
