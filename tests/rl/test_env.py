"""JactaEnv: TorchRL specs, Eq. 1 reward, truncation at the horizon, masked resets, demo-compatible keys, inputs
left as they are."""

from __future__ import annotations

import functools

import numpy as np
import pytest
import torch
from tensordict.nn import TensorDictModule
from torchrl.envs import ParallelEnv, RewardSum, SerialEnv, StepCounter, TransformedEnv
from torchrl.envs.utils import check_env_specs
from torchrl.modules import MLP

from jacta_rl.env import JactaEnv, is_success


@pytest.fixture(scope="module")
def env() -> JactaEnv:
    return JactaEnv("box_push_friction", num_envs=3, device="cpu")


def test_specs_pass_torchrl_checks(env: JactaEnv) -> None:
    check_env_specs(env)


def test_reward_is_zero_exactly_at_success(env: JactaEnv) -> None:
    td = env.reset()
    # world 0's box 2 cm short of the goal: d(s, g) / d(s0, g) = 0.02 / 1.0 <= ε = 0.05
    state = env.sim.get_state()
    state["qpos"][0, 1] = 1.5 - 0.02
    env.sim.set_state(state)
    out = env.step(td.set("action", torch.zeros(3, 1)))
    assert out["next", "reward"][:, 0].tolist() == [0.0, -1.0, -1.0]
    assert is_success(out["next", "reward"])[:, 0].tolist() == [True, False, False]


def test_truncation_at_the_task_horizon(env: JactaEnv) -> None:
    horizon = env.task.horizon
    rollout = env.rollout(horizon + 2, break_when_any_done=False)
    truncated = rollout["next", "truncated"][..., 0]
    assert not truncated[:, : horizon - 1].any()
    assert truncated[:, horizon - 1].all()
    assert not rollout["next", "terminated"].any()


def test_reset_mask_only_resets_masked_worlds(env: JactaEnv) -> None:
    td = env.reset()
    td = env.step(td.set("action", torch.ones(3, 1)))["next"]
    moved = td["observation"].clone()
    reset = env.reset(td.set("_reset", torch.tensor([[True], [False], [True]])))
    start = torch.cat((env.task.start_qpos, env.task.start_qvel))
    torch.testing.assert_close(reset["observation"][0], start)
    torch.testing.assert_close(reset["observation"][1], moved[1])


def test_sampled_goals_differ_and_respect_bounds() -> None:
    env = JactaEnv("box_push_2d_friction", num_envs=4, device="cpu", goal_bias=0.0, seed=3)
    goal = env.reset()["goal"]
    nq = env.task.nq
    assert (goal[:, :nq] >= env.task.qpos_lower - 1e-6).all() and (goal[:, :nq] <= env.task.qpos_upper + 1e-6).all()
    assert not torch.allclose(goal[0], goal[1])


def test_online_transitions_have_the_demo_layout(env: JactaEnv) -> None:
    """The keys and trailing shapes a demonstration carries (jacta_warp.planner.demos)."""
    rollout = env.rollout(3)
    nq, nv, nu = env.task.nq, env.task.nv, env.task.nu
    expected = {
        "observation": (nq + nv,),
        "goal": (nq + nv,),
        "action": (nu,),
        ("next", "observation"): (nq + nv,),
        ("next", "reward"): (1,),
        ("next", "invalid"): (1,),
        ("next", "done"): (1,),
        ("next", "terminated"): (1,),
        ("next", "truncated"): (1,),
    }
    for key, shape in expected.items():
        assert tuple(rollout[key].shape[2:]) == shape, key


def test_out_of_range_actions_are_executed_clamped_and_the_callers_action_is_left_alone() -> None:
    # JactaEnv wrote the clamped action into its input in place: the caller's tensor of 3.0 became 1.0
    env, clamped_env = (JactaEnv("box_push_friction", num_envs=3, device="cpu") for _ in range(2))
    action = torch.tensor([[3.0], [-2.0], [0.5]])
    with pytest.warns(UserWarning, match=r"outside \[-1, 1\] \(\|a\| = 3\) is executed clamped.*replay_transform"):
        out = env.step(env.reset().set("action", action))
    assert action[:, 0].tolist() == [3.0, -2.0, 0.5], "the caller's tensor is untouched"
    assert out["action"] is action, "the rollout keeps the policy's action, as TorchRL envs do"
    reference = clamped_env.step(clamped_env.reset().set("action", action.clamp(-1.0, 1.0)))
    torch.testing.assert_close(out["next", "observation"], reference["next", "observation"])
    strict = JactaEnv(env.task, num_envs=3, device="cpu", out_of_range="raise")
    with pytest.raises(ValueError, match=r"outside \[-1, 1\] \(\|a\| = 3; out_of_range='raise'\)"):
        strict.step(strict.reset().set("action", torch.tensor([[3.0], [0.0], [0.0]])))
    with pytest.raises(ValueError, match="out_of_range must be 'clamp' or 'raise'"):
        JactaEnv(env.task, num_envs=1, device="cpu", out_of_range="wrap")


def test_observation_keys_are_state_and_goal_and_invalid_is_a_done_key(env: JactaEnv) -> None:
    # success and invalid were observation keys: a policy built from env.observation_keys read the success flag
    assert env.observation_keys == ["goal", "observation"]
    assert sorted(env.done_keys) == ["done", "invalid", "terminated", "truncated"]
    policy = TensorDictModule(
        MLP(out_features=1, num_cells=[8], activate_last_layer=True), in_keys=env.observation_keys, out_keys=["action"]
    )
    rollout = env.rollout(3, policy)
    assert ("next", "invalid") in rollout.keys(True)
    assert "success" not in rollout.keys() and "success" not in rollout["next"].keys()
    transformed = TransformedEnv(env, StepCounter())
    transformed.append_transform(RewardSum())
    check_env_specs(transformed)  # the reward keys are still just "reward"; done keys end no episode early
    steps = transformed.rollout(env.task.horizon + 1, break_when_any_done=False)
    assert steps["next", "step_count"][:, -1, 0].tolist() == [1, 1, 1], "reset at the horizon, not before"


class _RisingAction:
    """A policy whose action changes every step (-0.6, -0.2, 0.2, 0.6, 1.0, 1.4, ...: clamped from the sixth on)."""

    def __init__(self):
        self.step = 0

    def __call__(self, td):
        self.step += 1
        return td.set("action", torch.full((*td.shape, 1), 0.4 * self.step - 1.0))


def test_batched_envs_execute_every_steps_action_and_keep_the_policys() -> None:
    # JactaEnv replaced the input's action entry: a ParallelEnv worker, which steps on the shared-memory buffer the
    # main process writes each action into, then executed its first action at every later step, silently
    make = functools.partial(JactaEnv, "box_push_friction", 1, "cpu")
    reference = make().rollout(8, _RisingAction(), break_when_any_done=False)
    assert reference["action"].max() > 1.0
    serial = SerialEnv(2, make)
    parallel = ParallelEnv(2, make, mp_start_method="fork")  # fork: a spawned worker imports the stack for ~40 s
    try:
        for batched in (serial, parallel):
            rollout = batched.rollout(8, _RisingAction(), break_when_any_done=False)
            for worker in range(2):
                torch.testing.assert_close(rollout["next", "observation"][worker], reference["next", "observation"])
                torch.testing.assert_close(rollout["action"][worker], reference["action"])  # the policy's, as given
    finally:
        serial.close()
        parallel.close()


def test_a_missing_action_is_a_clear_error(env: JactaEnv) -> None:
    with pytest.raises(KeyError, match=r"no 'action' entry \(\[3, 1\] in \[-1, 1\]\)"):
        env.step(env.reset())


def test_a_nan_action_flags_the_step_invalid(env: JactaEnv) -> None:
    td = env.reset()
    out = env.step(td.set("action", torch.tensor([[float("nan")], [0.0], [1.0]])))["next"]
    assert out["invalid"][:, 0].tolist() == [True, False, False]
    assert out["terminated"][:, 0].tolist() == [True, False, False]
    assert out["reward"][0, 0] == -1.0
    assert not env.rollout(3)["next", "invalid"].any()


def test_batch_size_and_default_device_follow_torchrl() -> None:
    env = JactaEnv("box_push", batch_size=[2])
    assert env.batch_size == torch.Size([2]) and env.num_envs == 2 and env.device == torch.device("cpu")
    assert JactaEnv("box_push", 2, batch_size=(2,)).num_envs == 2
    with pytest.raises(ValueError, match=r"num_envs=3 and batch_size=\[2\] disagree"):
        JactaEnv("box_push", 3, batch_size=[2])
    with pytest.raises(ValueError, match="one-dimensional"):
        JactaEnv("box_push", batch_size=[2, 2])
    for bad in (0, True, 2.0):  # True used to fail deep inside torch.zeros
        with pytest.raises(ValueError, match=rf"num_envs must be an integer >= 1, got {bad!r}"):
            JactaEnv("box_push", bad)
    for seed in (-1, 2**64, 1.5):  # -1 drew seed 2**64 - 1's episodes; the others failed inside torch
        with pytest.raises(ValueError, match=rf"JactaEnv: seed must be an integer in \[0, 2\*\*64\), got {seed!r}"):
            JactaEnv("box_push", 1, seed=seed)


def test_perturbed_starts_differ_stay_small_and_repeat_after_rewind() -> None:
    from jacta_rl.starts import StartNoise

    noise = StartNoise(robot=0.03, object=0.01)
    env = JactaEnv("box_push_friction", num_envs=8, device="cpu", start_noise=noise, seed=4)  # one start
    first = env.reset()["observation"]
    nominal = torch.cat((env.task.start_qpos, env.task.start_qvel))
    shift = first - nominal
    assert shift[:, 0].abs().max() <= 0.03 + 1e-6 and shift[:, 1].abs().max() <= 0.01 + 1e-6  # pusher, box
    assert shift[:, 0].std() > 0.005 and shift[:, 1].std() > 0.001, "every episode its own start"
    assert torch.equal(shift[:, 2:], torch.zeros_like(shift[:, 2:])), "velocities stay the start's"
    torch.testing.assert_close(env.sim.get_state()["setpoint"][:, 0], first[:, 0])
    env.reset()
    env.rewind()
    torch.testing.assert_close(env.reset()["observation"], first)
    with pytest.raises(ValueError, match="robot must be a finite number >= 0"):
        StartNoise(robot=-1.0)


def test_a_start_distribution_gives_every_episode_its_draw_and_noise_goes_on_top() -> None:
    from jacta_rl.starts import StartNoise
    from jacta_warp.task import load_task

    task = load_task("box_push")  # starts: pusher [-0.5, 0.5], box [8.5, 9.5]
    env = JactaEnv(task, num_envs=64, device="cpu", seed=5)
    first = env.reset()["observation"]
    qpos = first[:, : task.nq]
    assert ((qpos >= task.start_lower) & (qpos <= task.start_upper)).all()
    assert (qpos.amax(0) - qpos.amin(0) > 0.8).all(), "spread over the box"
    assert torch.equal(first[:, task.nq :], torch.zeros(64, task.nv)), "velocities: start.qvel"
    torch.testing.assert_close(env.sim.get_state()["setpoint"][:, 0], qpos[:, 0], msg="the pusher holds its start")
    torch.testing.assert_close(env.start_distance, env.distance_to_goal(first))
    assert not torch.equal(env.reset()["observation"], first), "a new draw per episode"
    env.rewind()
    assert torch.equal(env.reset()["observation"], first), "the same draws after a rewind"
    # the draws come from the env's generator, before the goals: starts and goals of a seed repeat together
    generator = torch.Generator().manual_seed(5)
    assert torch.equal(qpos, task.sample_starts(64, generator)[0])
    nominal = JactaEnv(task, num_envs=4, device="cpu", nominal_start=True, seed=5).reset()["observation"]
    assert torch.equal(nominal, torch.cat((task.start_qpos, task.start_qvel)).expand(4, -1))
    noisy = JactaEnv(task, num_envs=64, device="cpu", start_noise=StartNoise(robot=0.2), seed=5).reset()
    shift = noisy["observation"][:, 0] - qpos[:, 0]  # the same draws, then the pusher perturbed
    assert torch.equal(noisy["observation"][:, 1], qpos[:, 1]) and 0.0 < shift.abs().max() <= 0.2 + 1e-6


def test_free_object_starts_turn_about_the_vertical_only() -> None:
    from jacta_rl.starts import StartNoise, perturb_start
    from jacta_warp.simulator import start_state
    from jacta_warp.task import load_task

    task = load_task("spot_box_grasp")
    state = start_state(task, 16)
    moved = perturb_start(task, state, StartNoise(object=0.05), torch.Generator().manual_seed(0))["qpos"]
    adr = int(task.mj_model.jnt_qposadr[task.mj_model.joint("box").id])
    assert torch.equal(moved[:, adr + 2], state["qpos"][:, adr + 2]), "height unchanged"
    assert (moved[:, adr : adr + 2] - state["qpos"][:, adr : adr + 2]).abs().max() <= 0.05 + 1e-6
    quat = moved[:, adr + 3 : adr + 7]
    torch.testing.assert_close(quat.norm(dim=-1), torch.ones(16))

    # q' = q_z(δ) q: the box's up axis (R e_z) is that of the nominal orientation
    def up(q):
        w, x, y, z = q.unbind(-1)
        return torch.stack((2 * (x * z + w * y), 2 * (y * z - w * x), 1 - 2 * (x * x + y * y)), -1)

    torch.testing.assert_close(up(quat), up(state["qpos"][:, adr + 3 : adr + 7]), atol=1e-5, rtol=0)
    assert not torch.allclose(quat, state["qpos"][:, adr + 3 : adr + 7])


def test_goal_fn_is_the_hook_for_a_task_goal_distribution() -> None:
    def goals(n: int, generator: torch.Generator) -> torch.Tensor:
        task = env.task
        goal = torch.cat((task.goal_qpos, task.goal_qvel)).expand(n, -1).clone()
        goal[:, 1] += torch.rand(n, generator=generator) * 0.1
        return goal

    env = JactaEnv("box_push", num_envs=4, device="cpu", goal_fn=goals)
    goal = env.reset()["goal"]
    assert goal[:, 1].min() >= 1.5 and goal[:, 1].unique().numel() == 4


def test_an_action_of_another_real_dtype_is_executed_as_float32_and_a_bool_one_is_refused(env: JactaEnv) -> None:
    reference = env.step(env.reset().set("action", torch.tensor([[1.0], [0.0], [-1.0]])))["next", "observation"]
    for dtype in (torch.float64, torch.int64):
        out = env.step(env.reset().set("action", torch.tensor([[1], [0], [-1]], dtype=dtype)))
        torch.testing.assert_close(out["next", "observation"], reference)
    with pytest.raises(TypeError, match=r"JactaEnv.step: the action must be a real-valued tensor .* got torch.bool"):
        env.step(env.reset().set("action", torch.ones(3, 1, dtype=torch.bool)))  # read as 1.0, unsaid


def test_bad_constructor_arguments_name_themselves() -> None:
    for bias in (-1.0, 2.0, float("nan"), True):  # -1 and nan sampled every goal, 2 none, unsaid
        with pytest.raises(ValueError, match=rf"JactaEnv: goal_bias is a probability in \[0, 1\], got {bias!r}"):
            JactaEnv("box_push", 1, goal_bias=bias)
    with pytest.raises(TypeError, match="expected a Task or a task name, got int 3"):  # was an AttributeError
        JactaEnv(3, 1)
    with pytest.raises(TypeError, match="start_noise must be a StartNoise"):  # failed at the first reset
        JactaEnv("box_push", 1, start_noise=0.1)
    env = JactaEnv("box_push", 1, seed=np.int64(3))  # a NumPy integer was refused as "not an integer"
    env.set_seed(np.uint32(4))
    assert env._seed == 4 and type(env._seed) is int


def test_goal_fn_returning_non_finite_goals_is_refused() -> None:
    env = JactaEnv("box_push", 2, goal_fn=lambda n, g: torch.full((n, 4), float("nan")))
    with pytest.raises(ValueError, match="goal_fn returned a non-finite goal"):  # every reward was -1, unsaid
        env.reset()
    env = JactaEnv("box_push", 2, goal_fn=lambda n, g: np.zeros((n, 4)))  # an array failed on .to
    assert env.reset()["goal"].dtype == torch.float32
