"""Start-state distributions: small seeded perturbations of a task's start state, for evaluation.

A task without a ``start_distribution`` has one start state, so noiseless evaluation episodes from it are
identical and a success rate over them is 0 or 1. ``StartNoise`` draws each episode's start uniformly around
the nominal one:

- every robot joint (slide or hinge) by ±``robot`` (m or rad); the position setpoint follows it, so
  the robot rests where it starts;
- object joints in the horizontal plane only, so a resting object neither sinks into nor floats above
  its support: slide joints whose axis is horizontal by ±``object`` m, hinge joints about the vertical
  axis by ±``object`` rad, free joints by ±``object`` m in x and y and a rotation of ±``object`` rad
  about the world's vertical axis (vertical slides, tilting hinges and ball joints keep their value);
- the result clamped to the ranges of limited joints (not to the planner's ``state_bounds``, which may
  start at the nominal start); velocities stay those of the start state.

Perturbed robot and object can touch where the nominal ones nearly do (fingers at a box); MuJoCo then
separates them in the first physics steps.

A task with a ``start_distribution`` states its own starts: ``JactaEnv`` draws them, and evaluation
(``evaluation_noise``) uses those draws in place of the perturbations (a perturbation on top would widen the
task's box, partly beyond it).
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
import torch
from tensordict import TensorDictBase

from jacta_warp.task import Task
from jacta_warp.task_checks import limited_joint_ranges


@dataclass(frozen=True)
class StartNoise:
    """Half-widths of the uniform start perturbations: ``robot`` for robot joints, ``object`` for object
    joints (m for positions, rad for angles); zeros give the nominal start."""

    robot: float = 0.0
    object: float = 0.0

    def __post_init__(self) -> None:
        for name in ("robot", "object"):
            value = getattr(self, name)
            if not (value >= 0.0 and np.isfinite(value)):
                raise ValueError(f"start noise {name} must be a finite number >= 0, got {value}")

    @property
    def nominal(self) -> bool:
        return self.robot == 0.0 and self.object == 0.0


def evaluation_noise(task: Task, robot: float, object: float) -> StartNoise:
    """The perturbations of evaluation episodes: ±``robot``, ±``object`` around a task's one start state, none for a
    task with a start distribution (its draws are the stated start distribution)."""
    return StartNoise() if task.has_start_distribution else StartNoise(robot, object)


def _perturbed_coordinates(task: Task) -> tuple[list[int], list[int], list[int]]:
    """qpos addresses moved by ±robot, by ±object, and the quaternion addresses (w) of free object joints."""
    m = task.mj_model
    robot = task.robot_qpos.tolist()
    planar, free = [], []
    for name in task.spec.object_joints:
        j = m.joint(name).id
        kind, adr, axis = int(m.jnt_type[j]), int(m.jnt_qposadr[j]), m.jnt_axis[j]
        if kind == mujoco.mjtJoint.mjJNT_SLIDE and abs(axis[2]) < 0.5:
            planar.append(adr)
        elif kind == mujoco.mjtJoint.mjJNT_HINGE and abs(axis[2]) > 0.5:
            planar.append(adr)
        elif kind == mujoco.mjtJoint.mjJNT_FREE:
            planar += [adr, adr + 1]
            free.append(adr + 3)
    return robot, planar, free


def _joint_ranges(task: Task, addresses: list[int]) -> tuple[torch.Tensor, torch.Tensor]:
    """[nq] lower and upper qpos limits: the range of limited slide/hinge joints at ``addresses``, else ±inf."""
    lower, upper = torch.full((task.nq,), -torch.inf), torch.full((task.nq,), torch.inf)
    for _, adr, low, high in limited_joint_ranges(task.mj_model):
        if adr in addresses:
            lower[adr], upper[adr] = low, high
    return lower, upper


def perturb_start(task: Task, state: TensorDictBase, noise: StartNoise, generator: torch.Generator) -> TensorDictBase:
    """Start states [n] (``qpos``, ``qvel``, ``act``, ``setpoint`` as ``start_state``) perturbed by ``noise``,
    drawn from ``generator``; a new TensorDict."""
    if noise.nominal:
        return state
    qpos = state["qpos"].clone()
    n, device = qpos.shape[0], qpos.device
    robot, planar, free = _perturbed_coordinates(task)

    def uniform(count: int, half_width: float) -> torch.Tensor:
        return (2.0 * torch.rand(n, count, generator=generator, device=device) - 1.0) * half_width

    if robot:
        qpos[:, robot] += uniform(len(robot), noise.robot)
    if planar:
        qpos[:, planar] += uniform(len(planar), noise.object)
    for w in free:  # q' = q_z(δ) ⊗ q: a rotation by δ about the world's vertical axis
        half = uniform(1, noise.object)[:, 0] / 2
        c, s = torch.cos(half), torch.sin(half)
        qw, qx, qy, qz = qpos[:, w : w + 4].unbind(-1)
        qpos[:, w : w + 4] = torch.stack((c * qw - s * qz, c * qx - s * qy, c * qy + s * qx, c * qz + s * qw), -1)
    lower, upper = _joint_ranges(task, robot + planar)
    qpos = torch.minimum(torch.maximum(qpos, lower.to(device)), upper.to(device))
    out = state.clone()
    out["qpos"] = qpos
    out["setpoint"] = qpos[:, task.robot_qpos.to(device)].clone()
    return out
