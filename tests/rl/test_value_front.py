"""jacta_rl.value_front: steps before each demo's end, and the critic's values by those steps."""

from __future__ import annotations

import pytest
import torch
from tensordict import TensorDict

from jacta_rl.value_front import optimal_value, steps_to_end, value_along_demos


def test_steps_to_end_counts_down_to_each_demos_last_step() -> None:
    done = torch.tensor([0, 0, 1, 0, 1, 0], dtype=torch.bool)[:, None]
    assert steps_to_end(done).tolist() == [2, 1, 0, 1, 0, -1]  # the last row ends no demo


def transitions(k: list[int], action: list[float]) -> TensorDict:
    """Flat demo transitions whose observation[:, 0] is the steps before the end (as ``k``)."""
    m = len(k)
    done = torch.zeros(m, 1, dtype=torch.bool)
    done[[i for i, s in enumerate(k) if s == 0]] = True
    obs = torch.stack((torch.tensor(k, dtype=torch.float32), torch.zeros(m)), -1)
    td = TensorDict({"observation": obs, "goal": torch.zeros(m, 2), "action": torch.tensor(action)[:, None]}, [m])
    td["next", "done"] = done
    return td


def test_value_along_demos_takes_medians_by_steps_before_the_end() -> None:
    data = transitions([2, 1, 0, 1, 0], [0.0, 0.5, 0.0, -0.5, 0.0])

    def critic(obs: torch.Tensor, goal: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        return -obs[:, :1] + 0.5 * action  # Q = -k + a / 2: a spread of 1 over the probes a, 0, -1, +1

    table = value_along_demos(critic, data, gamma=0.5)
    assert table["steps_to_end"] == [0, 1, 2] and table["count"] == [2, 2, 1]
    assert table["q_demo"] == pytest.approx([0.0, -1.0, -2.0])  # k = 1: -1 + 0.25 and -1 - 0.25
    assert table["q_spread"] == pytest.approx([1.0, 1.0, 1.0])
    assert table["optimal"] == pytest.approx([0.0, -1.0, -1.5])
    assert optimal_value(torch.tensor([3]), 0.5).tolist() == pytest.approx([-1.75])


def test_value_along_demos_refuses_transitions_that_end_no_demo() -> None:
    data = transitions([1, 1], [0.0, 0.0])
    data["next", "done"] = torch.zeros(2, 1, dtype=torch.bool)
    with pytest.raises(ValueError, match="no demo ends"):
        value_along_demos(lambda o, g, a: a, data, gamma=0.98)
