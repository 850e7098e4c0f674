"""Node rewards against hand-computed distance, proximity and reachability terms (paper Sec. 4.2, App. A)."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch
from conftest import cached_task

from jacta_warp.planner.rewards import (
    distance_reward,
    proximity_reward,
    reachability_measure,
    reachability_reward,
    weighted_distance,
)


def test_box_push_2d_distance_weights_by_hand() -> None:
    # tangent state (dq, dqvel) over (pusher_x, pusher_y, box_x, box_y): robot weights 0, box 1 and 0.1
    weights = torch.tensor([0.0, 0.0, 1.0, 1.0, 0.0, 0.0, 0.1, 0.1])
    assert torch.allclose(cached_task("box_push_2d").distance_weights, weights)


@pytest.mark.parametrize("name", ["box_push", "box_push_2d", "planar_hand"])
def test_weighted_distance_by_hand(name: str) -> None:
    task = cached_task(name)
    assert task.layout.quat_qpos.numel() == 0 and task.nq == task.nv  # every coordinate subtracts plainly
    qpos, qvel = torch.randn(6, task.nq, dtype=torch.float64), torch.randn(6, task.nv, dtype=torch.float64)
    goal_qpos, goal_qvel = torch.randn(task.nq, dtype=torch.float64), torch.randn(task.nv, dtype=torch.float64)
    w = task.distance_weights.double().numpy()
    expected = [
        -math.sqrt(
            sum(w[j] * (qpos[b, j].item() - goal_qpos[j].item()) ** 2 for j in range(task.nv))
            + sum(w[task.nv + j] * (qvel[b, j].item() - goal_qvel[j].item()) ** 2 for j in range(task.nv))
        )
        for b in range(6)
    ]
    expected = torch.tensor(expected, dtype=torch.float64)
    assert torch.allclose(distance_reward(task, qpos, qvel, goal_qpos, goal_qvel), expected, atol=1e-12)
    assert torch.allclose(weighted_distance(task, qpos, qvel, goal_qpos, goal_qvel), -expected, atol=1e-12)


def test_distance_of_box_push_2d_by_hand() -> None:
    task = cached_task("box_push_2d")
    qpos, qvel = torch.tensor([9.0, -7.0, 1.5, 0.4]), torch.tensor([5.0, 5.0, 0.3, -0.1])
    goal_qpos, goal_qvel = torch.tensor([0.0, 0.0, 1.2, 0.0]), torch.zeros(4)
    # box: Δ = (0.3, 0.4), Δv = (0.3, -0.1); the pusher has zero weight
    expected = math.sqrt(0.3**2 + 0.4**2 + 0.1 * (0.3**2 + 0.1**2))
    assert math.isclose(float(weighted_distance(task, qpos, qvel, goal_qpos, goal_qvel)), expected, rel_tol=1e-6)


def test_proximity_reward_by_hand() -> None:
    sensor = torch.tensor([[3.0, 4.0], [0.0, 0.0], [1.0, -2.0]])
    weight = 0.25
    expected = torch.tensor([-math.sqrt(0.25 * 25.0), 0.0, -math.sqrt(0.25 * 5.0)])
    assert torch.allclose(proximity_reward(sensor, weight), expected, atol=1e-7)


@pytest.mark.parametrize("name", ["box_push_2d", "planar_hand"])
def test_reachability_measure_matches_numpy_inverse(name: str) -> None:
    task = cached_task(name)
    batch, mu = 5, 0.01
    qpos = torch.randn(batch, task.nq, dtype=torch.float64)
    goal = torch.randn(task.nq, dtype=torch.float64).expand(batch, -1)
    jac = torch.randn(batch, 2 * task.nv, task.nu, dtype=torch.float64)
    got = reachability_measure(task, qpos, goal, jac, mu)
    obj = task.object_dofs.numpy()
    assert np.array_equal(obj, task.object_qpos.numpy())  # no quaternions: object qpos and dofs coincide
    for b in range(batch):
        delta = qpos[b].numpy()[obj] - goal[b].numpy()[obj]
        b_o = jac[b].numpy()[obj, :]
        expected = delta @ np.linalg.inv(b_o @ b_o.T + mu * np.eye(len(obj))) @ delta
        assert math.isclose(float(got[b]), float(expected), rel_tol=1e-9)


def test_reachability_measure_ignores_robot_rows() -> None:
    task = cached_task("box_push_2d")
    qpos, goal = torch.tensor([[0.7, 0.1, 1.0, 0.5]]), torch.tensor([[0.0, 0.0, 1.5, 0.0]])
    jac = torch.zeros(1, 2 * task.nv, task.nu)
    jac[0, 0, 0] = jac[0, 1, 1] = 100.0  # robot rows only: B_o = 0, so m = |Δ_o|² / μ
    expected = (0.5**2 + 0.5**2) / 0.1
    assert math.isclose(float(reachability_measure(task, qpos, goal, jac, 0.1)), expected, rel_tol=1e-5)


def test_reachability_measure_of_a_steep_float32_jacobian_is_finite_and_exact() -> None:
    """A Jacobian across a switching contact (entries 1e4, rank 1 in the object rows): μ vanishes next to
    B_o B_oᵀ in float32, so the system is solved in float64; a non-finite one falls back to |Δ_o|² / μ."""
    task = cached_task("planar_hand")
    mu = 1e-3
    qpos, goal = torch.zeros(2, task.nq), torch.zeros(2, task.nq)
    obj = task.object_dofs
    goal[:, obj] = torch.tensor([0.1, 0.2, 3.0])
    jac = torch.zeros(2, 2 * task.nv, task.nu)
    jac[0, obj, 0] = torch.tensor([1e4, 2e4, -1e4])
    jac[1, obj[0], 1] = float("nan")
    got = reachability_measure(task, qpos, goal, jac, mu)
    delta = -goal[0, obj].double().numpy()
    b_o = jac[0, obj].double().numpy()
    expected = delta @ np.linalg.inv(b_o @ b_o.T + mu * np.eye(3)) @ delta
    assert got.dtype == torch.float32 and torch.isfinite(got).all()
    assert math.isclose(float(got[0]), float(expected), rel_tol=1e-4)
    assert math.isclose(float(got[1]), float((delta**2).sum() / mu), rel_tol=1e-5)


def test_reachability_reward_clipping_and_log() -> None:
    m_min, weight = 1e-3, 0.01
    measure = torch.tensor([0.0, 5e-4, 1e-3, 2e-3, 1.0], dtype=torch.float64)
    expected = torch.tensor([0.0, 0.0, 0.0, -0.01 * math.log(2.0), -0.01 * math.log(1000.0)], dtype=torch.float64)
    assert torch.allclose(reachability_reward(measure, weight, m_min), expected, atol=1e-12)
