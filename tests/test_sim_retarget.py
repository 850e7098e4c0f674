"""``action.multi_step: retarget`` on both backends: every base step of a k-step action re-aims at the
current robot position plus the action (the public reference's end mode), against a plain mj_step loop."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from conftest import BACKENDS, cached_task, plain_mujoco_rollout, retargeting_task
from test_sim import NWORLD, QPOS_TOL, QVEL_TOL, scenario

from jacta_warp.backends import make_sim
from jacta_warp.mujoco_sim import MujocoSim
from jacta_warp.simulator import start_state

TASKS = ["box_push_friction", "box_push_2d_friction", "planar_hand_flip"]


def _sim(name: str, backend: str, dtype: torch.dtype = torch.float32):
    task = retargeting_task(name)
    if backend == "mujoco":
        return MujocoSim(task, NWORLD, dtype=dtype)
    return make_sim(task, NWORLD, "cpu", backend)


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("name", TASKS)
def test_retargeted_rollout_matches_a_plain_mj_step_loop(name: str, backend: str) -> None:
    state, action, k = scenario(name, NWORLD)
    dtype = torch.float64 if backend == "mujoco" else torch.float32
    out = _sim(name, backend, dtype).rollout(state, action, k, record_steps=True)
    loop = plain_mujoco_rollout(retargeting_task(name), state, action, k)
    tol = 1e-7 if backend == "mujoco" else QPOS_TOL
    assert out["valid"].all()
    np.testing.assert_allclose(out["qpos"].double().numpy(), loop["qpos"], atol=tol, rtol=0)
    np.testing.assert_allclose(
        out["qvel"].double().numpy(), loop["qvel"], atol=1e-6 if backend == "mujoco" else QVEL_TOL
    )
    recorded = torch.arange(int(k.max()))[None] < k[:, None]
    steps = out["steps"]["qpos"][recorded].double().numpy()
    np.testing.assert_allclose(steps, loop["steps_qpos"][recorded.numpy()], atol=tol, rtol=0)


@pytest.mark.parametrize("backend", BACKENDS)
def test_each_base_step_aims_at_the_position_it_starts_from_plus_the_action(backend: str) -> None:
    task = retargeting_task("box_push_2d_friction")
    state, action, k = scenario("box_push_2d_friction", NWORLD)
    out = _sim("box_push_2d_friction", backend).rollout(state, action, k, record_steps=True)
    steps, robot = out["steps"], task.robot_qpos
    before = torch.cat((state["qpos"][:, None].float(), steps["qpos"][:, :-1]), dim=1)[..., robot]
    aim = torch.clamp(before + action[:, None], task.ctrl_lower, task.ctrl_upper)
    recorded = torch.arange(int(k.max()))[None] < k[:, None]
    torch.testing.assert_close(steps["setpoint"][recorded], aim[recorded], atol=1e-5, rtol=0)
    last = (k.long() - 1)[:, None, None].expand(-1, 1, task.nu)
    torch.testing.assert_close(out["setpoint"], aim.gather(1, last)[:, 0], atol=1e-5, rtol=0)


@pytest.mark.parametrize("backend", BACKENDS)
def test_a_free_robot_travels_about_k_actions_and_one_step_actions_are_unchanged(backend: str) -> None:
    """box_push_friction's pusher far from the box: a 3-step action goes about 3 x as far as with ``ramp``;
    1-step actions are the same under both laws."""
    name = "box_push_friction"
    state = start_state(retargeting_task(name), NWORLD)
    action = retargeting_task(name).action_magnitude.expand(NWORLD, -1) * 0.5
    ramp = make_sim(cached_task(name), NWORLD, "cpu", backend)
    retargeted = _sim(name, backend)
    far = retargeted.rollout(state, action, 3)["setpoint"] - state["setpoint"]
    near = ramp.rollout(state, action, 3)["setpoint"] - state["setpoint"]
    assert (far > 2.5 * near).all() and (far < 3.0 * near + 1e-6).all()
    one_r, one_p = retargeted.rollout(state, action, 1), ramp.rollout(state, action, 1)
    torch.testing.assert_close(one_r["qpos"], one_p["qpos"], atol=1e-7, rtol=0)
