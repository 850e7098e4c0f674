"""The simulator interface: what the planner, the Jacobians, ``JactaEnv`` and the benchmark use.

Two backends implement it (``jacta_warp.backends`` picks one): ``BatchedSim`` (MuJoCo Warp, float32,
CPU or CUDA; ``jacta_warp/sim.py``) and ``MujocoSim`` (MuJoCo's threaded C rollout, float64, CPU;
``jacta_warp/mujoco_sim.py``). Both compute the same thing. State in and out is a TensorDict
``[nworld]`` with

    qpos      [nworld, nq]   joint positions
    qvel      [nworld, nv]   joint velocities
    act       [nworld, na]   actuator activations
    setpoint  [nworld, nu]   last commanded absolute position of each actuator

``rollout(state, action, k)`` applies a relative position action ``[nworld, nu]`` for ``k[w]`` base
action steps (``task.action_time_step`` each) in world ``w``. The position reference is the
first-order hold of the paper's Appendix A: it moves linearly from the last setpoint to
``qpos_robot + action`` (clamped to the actuator's ctrlrange) over the whole ``k[w]`` steps and is
updated every ``task.control_substeps`` physics steps. A task whose ``action.multi_step`` is
``retarget`` re-aims every base step instead (``retarget``, below). A world's end state is recorded at its own
``k``; ``start`` / ``advance`` / ``finished`` / ``end_state`` let a caller restart each world as soon
as its action ends (continuous batching).

A world whose state turns non-finite, leaves the sanity bounds (checked after every reference
update) or loses contacts is flagged ``valid=False`` and reset to its start state, never disturbing
the others. A world whose start state or command is non-finite is invalid from the start: it
simulates the task's start state holding its setpoint.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import ClassVar

import numpy as np
import torch
from tensordict import TensorDict

from jacta_warp.task import Task


def device_type(device: str | torch.device | None) -> str:
    """``"cpu"`` or ``"cuda"``: the kind of device ``device`` names (``None``/``"auto"``: the one ``resolve_device``
    would take), without checking that a named CUDA device exists; ValueError for anything else."""
    if device is None or device == "auto":
        return "cuda" if torch.cuda.is_available() else "cpu"
    try:
        parsed = torch.device(device)
    except (RuntimeError, TypeError) as err:
        raise ValueError(f"device={device!r} is not a device (use cpu, cuda, cuda:N or auto)") from err
    if parsed.type not in ("cpu", "cuda"):
        raise ValueError(f"device={str(parsed)!r}: only cpu and cuda devices are supported")
    return parsed.type


def resolve_device(device: str | torch.device | None) -> torch.device:
    """``None`` or ``"auto"`` -> cuda if available, else cpu; ``"cuda[:N]"`` must name a device that exists
    (ValueError otherwise, so the command-line tools say so in one line instead of failing deep in a library)."""
    if device_type(device) == "cpu":
        return torch.device("cpu")
    device = torch.device("cuda" if device is None or device == "auto" else device)
    if not torch.cuda.is_available():
        raise ValueError(f"device={str(device)!r}: no CUDA device is available here (use device=cpu or device=auto)")
    if device.index is None:
        return torch.device("cuda", torch.cuda.current_device())
    if device.index >= torch.cuda.device_count():
        raise ValueError(f"device={str(device)!r}: this machine has {torch.cuda.device_count()} CUDA device(s)")
    return device


def start_state(task: Task, n: int, device: str | torch.device = "cpu") -> TensorDict:
    """The task's nominal start state (``start``) repeated ``n`` times, TensorDict [n]; see ``state_at``.
    Draws of its ``start_distribution`` are ``state_at(task, *task.sample_starts(n, generator))``."""
    return state_at(task, task.start_qpos.to(device).expand(n, -1), task.start_qvel.to(device).expand(n, -1))


def state_at(task: Task, qpos: torch.Tensor, qvel: torch.Tensor) -> TensorDict:
    """Simulator states [n] at qpos [n, nq], qvel [n, nv] (copied): zero activations, setpoint = robot joint
    positions (the robot holds where it is), on ``qpos``'s device."""
    n, device = qpos.shape[0], qpos.device
    qpos = qpos.clone()
    return TensorDict(
        {
            "qpos": qpos,
            "qvel": qvel.to(device).clone(),
            "act": torch.zeros(n, task.mj_model.na, device=device),
            "setpoint": qpos[:, task.robot_qpos.to(device)].clone(),
        },
        batch_size=[n],
        device=device,
    )


@dataclass(frozen=True)
class ActionStart:
    """What a world starts an action from (``action_start``), [nworld, ...] in the backend's dtype."""

    qpos: torch.Tensor
    """[n, nq] start positions; a non-finite start state is replaced by the task's start state."""
    qvel: torch.Tensor
    """[n, nv] start velocities (zero where replaced)."""
    act: torch.Tensor
    """[n, na] start activations (zero where replaced)."""
    setpoint_from: torch.Tensor
    """[n, nu] where the reference ramp starts: the last setpoint."""
    setpoint_to: torch.Tensor
    """[n, nu] where it ends: qpos_robot + action clamped to ctrlrange (the start where not commanded)."""
    commanded: torch.Tensor
    """[n] bool: start state, setpoint and action are finite (the world starts valid)."""


def action_start(task: Task, state: TensorDict, action: torch.Tensor, dtype: torch.dtype) -> ActionStart:
    """The first-order-hold start of ``action`` [n, nu] from ``state`` [n], shared by both backends."""
    device = action.device
    qpos, qvel, act = (state[key].to(device, dtype) for key in ("qpos", "qvel", "act"))
    setpoint, action = state["setpoint"].to(device, dtype), action.to(dtype)
    robot = task.robot_qpos.to(device)
    finite = torch.isfinite(qpos).all(1) & torch.isfinite(qvel).all(1) & torch.isfinite(act).all(1)
    qpos = torch.where(finite[:, None], qpos, task.start_qpos.to(device, dtype))
    qvel = torch.where(finite[:, None], qvel, 0.0)
    act = torch.where(finite[:, None], act, 0.0)
    commanded = finite & torch.isfinite(action).all(dim=1) & torch.isfinite(setpoint).all(dim=1)
    start = torch.where(commanded[:, None], setpoint, qpos[:, robot])
    target = action_target(task, qpos, action)
    return ActionStart(qpos, qvel, act, start, torch.where(commanded[:, None], target, start), commanded)


def action_target(task: Task, qpos: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
    """Where ``action`` [n, nu] aims from ``qpos`` [n, nq]: q_robot + action clamped to the ctrlrange, [n, nu]
    in ``action``'s dtype."""
    dtype, device = action.dtype, action.device
    lower, upper = task.ctrl_lower.to(device, dtype), task.ctrl_upper.to(device, dtype)
    return torch.clamp(qpos[:, task.robot_qpos.to(device)].to(dtype) + action, lower, upper)


def retarget(
    task: Task,
    qpos: torch.Tensor,
    action: torch.Tensor,
    setpoint_from: torch.Tensor,
    setpoint_to: torch.Tensor,
    count: torch.Tensor,
    total: torch.Tensor,
    valid: torch.Tensor,
) -> None:
    """Re-aim the next base step of every valid world inside an action (``action.multi_step: retarget``), in place.

    Both backends keep one linear ramp per action, ``from + (c / total) (to - from)`` at reference update
    c of ``total = k n_c``. At the start of base step j (c = j n_c, 0 <= j < k), base step j must ramp from
    the setpoint reached so far, S = ramp(c), to G = clamp(q_robot + action) over its n_c updates. The line
    through (j n_c, S) and ((j + 1) n_c, G) is the ramp with from = S - j (G - S) and to = S + (k - j) (G - S):
    the kernels stay as they are, and the recorded setpoint after base step j, ramp((j + 1) n_c), is G.
    Worlds that are invalid or whose action has ended keep their ends.

    Args:
        qpos: [n, nq] current positions; action: [n, nu] the worlds' relative commands;
        setpoint_from, setpoint_to: [n, nu] the ramp ends, overwritten; count, total: [n] reference updates
            done and in the whole action; valid: [n] bool.
    """
    dtype = setpoint_from.dtype
    c, n_c = count.to(dtype)[:, None], float(task.control_steps)
    reached = setpoint_from + (c / total.to(dtype)[:, None]) * (setpoint_to - setpoint_from)
    step = action_target(task, qpos, action.to(dtype)) - reached
    j, k = c / n_c, total.to(dtype)[:, None] / n_c
    use = (valid & (count < total))[:, None]
    setpoint_from.copy_(torch.where(use, reached - j * step, setpoint_from))
    setpoint_to.copy_(torch.where(use, reached + (k - j) * step, setpoint_to))


class Simulator(ABC):
    """``nworld`` worlds of one task stepped with first-order-hold position commands (module docstring).

    Args:
        task: the task whose model is simulated.
        nworld: number of worlds.
        device: the torch device of every tensor in and out.
        max_action_steps: largest ``k`` a rollout accepts (the planner's k_max).
    """

    backend: ClassVar[str]
    """``"warp"`` or ``"mujoco"``."""
    setpoint: torch.Tensor
    """[nworld, nu] last commanded absolute position of each actuator."""

    def __init__(self, task: Task, nworld: int, device: torch.device, max_action_steps: int):
        if not isinstance(task, Task):
            raise TypeError(f"task must be a Task (jacta_warp.load_task), got {type(task).__name__} {task!r}")
        for name, value in (("nworld", nworld), ("max_action_steps", max_action_steps)):
            if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < 1:
                raise ValueError(f"{name} must be an integer >= 1, got {value!r}")
        nworld, max_action_steps = int(nworld), int(max_action_steps)
        self.task = task
        self.nworld = nworld
        self.device = device
        self.max_action_steps = max_action_steps
        self.retargets = task.spec.action.multi_step == "retarget"
        """Every base step of a multi-step action re-aims at the current robot position (``retarget``)."""

    # ------------------------------------------------------------------------- state access
    @property
    @abstractmethod
    def qpos(self) -> torch.Tensor:
        """[nworld, nq] current joint positions (read only; write with ``set_state``)."""

    @property
    @abstractmethod
    def qvel(self) -> torch.Tensor:
        """[nworld, nv] current joint velocities (read only)."""

    @property
    @abstractmethod
    def act(self) -> torch.Tensor:
        """[nworld, na] current actuator activations (read only)."""

    def default_state(self, n: int | None = None) -> TensorDict:
        """The task's start state repeated ``n`` (default nworld) times."""
        return start_state(self.task, self.nworld if n is None else n, self.device)

    def reset(self) -> None:
        """Put every world at the task's start state."""
        self.set_state(self.default_state())

    def get_state(self, index: torch.Tensor | slice | None = None) -> TensorDict:
        """Copy of the state of the worlds selected by ``index`` (indices, bool mask or slice; all if None)."""
        index = slice(None) if index is None else index
        qpos = self.qpos[index]
        return TensorDict(
            {
                "qpos": qpos.clone(),
                "qvel": self.qvel[index].clone(),
                "act": self.act[index].clone(),
                "setpoint": self.setpoint[index].clone(),
            },
            batch_size=[qpos.shape[0]],
            device=self.device,
        )

    def set_state(self, state: TensorDict, index: torch.Tensor | slice | None = None) -> None:
        """Write ``state`` into the worlds selected by ``index`` (all if None), in place."""
        index = slice(None) if index is None else index
        self._check_state(state, self.setpoint[index].shape[0])
        self._write_state(state, index)
        self.setpoint[index] = state["setpoint"].to(self.setpoint)

    @abstractmethod
    def _write_state(self, state: TensorDict, index: torch.Tensor | slice) -> None:
        """Write qpos, qvel and act of ``state`` (checked) into the worlds at ``index``."""

    # ------------------------------------------------------------------------- rollout
    def rollout(
        self,
        state: TensorDict,
        action: torch.Tensor,
        k: torch.Tensor | int = 1,
        *,
        k_max: int | None = None,
        record_steps: bool = False,
    ) -> TensorDict:
        """Apply relative position actions for ``k`` base steps in every world.

        Args:
            state: start states, TensorDict [nworld] (qpos, qvel, act, setpoint).
            action: [nworld, nu] relative position command, joint units.
            k: [nworld] int base action steps per world (1..max_action_steps), or one int for all.
            k_max: the largest value in ``k``, if the caller knows it (saves a device sync; a ``k`` on the CPU is
                checked against it, on CUDA a ``k`` above it is the caller's error).
            record_steps: also return the state after each base step under ``"steps"``.

        Returns:
            TensorDict [nworld] with the end states (qpos, qvel, act, setpoint), ``sensor``
            [nworld, n_sensors] proximity distances (m) at the end state, ``valid`` [nworld] bool,
            and with ``record_steps`` a TensorDict ``steps`` [nworld, k_max] of the same keys
            (entries past a world's own k are undefined).
        """
        k, k_max = self._check_k(k, k_max)
        self.start(state, action, k)
        self.advance(k_max)
        out = self.end_state()
        if record_steps:
            out["steps"] = self._recorded_steps(k_max)
        return out

    @abstractmethod
    def _recorded_steps(self, k_max: int) -> TensorDict:
        """TensorDict [nworld, k_max] of the state after each base step of the last actions (copies)."""

    # ------------------------------------------------------------------------- continuous batching
    def start(
        self, state: TensorDict, action: torch.Tensor, k: torch.Tensor | int, mask: torch.Tensor | None = None
    ) -> None:
        """Begin new actions in the worlds selected by ``mask`` ([nworld] bool; all if None).

        ``state`` [nworld], ``action`` [nworld, nu] and ``k`` [nworld] are full-size; rows outside
        the mask are ignored and those worlds go on with the action they are in. Together with
        ``advance`` and ``finished`` this lets a caller restart each world as soon as its own action
        ends, so no world idles while longer actions finish.
        """
        n = self.nworld
        self._check_state(state, n)
        if not isinstance(action, torch.Tensor):
            raise TypeError(f"action must be a torch.Tensor [{n}, {self.task.nu}], got {type(action).__name__}")
        if tuple(action.shape) != (n, self.task.nu):
            raise ValueError(f"action has shape {list(action.shape)}, expected [{n}, {self.task.nu}]")
        if mask is not None and (
            not isinstance(mask, torch.Tensor) or tuple(mask.shape) != (n,) or mask.dtype != torch.bool
        ):
            found = f"{mask.dtype} {list(mask.shape)}" if isinstance(mask, torch.Tensor) else type(mask).__name__
            raise ValueError(f"mask must be a bool tensor of shape [{n}], got {found}")
        k, _ = self._check_k(k, self.max_action_steps if mask is not None else None, mask)
        self._begin(state, action.to(self.device), k.to(self.device), mask)

    @abstractmethod
    def _begin(self, state: TensorDict, action: torch.Tensor, k: torch.Tensor, mask: torch.Tensor | None) -> None:
        """Load checked actions into the masked worlds (``action_start`` gives what they start from)."""

    @abstractmethod
    def advance(self, base_steps: int = 1) -> None:
        """Run every world for ``base_steps`` base action steps."""

    @abstractmethod
    def finished(self) -> torch.Tensor:
        """[nworld] bool: the world's action has ended (its end state is in ``end_state``)."""

    @abstractmethod
    def end_state(self) -> TensorDict:
        """End states of the worlds' last finished actions (copies), as returned by ``rollout``;
        also sets ``setpoint`` to the commanded end of each world's action."""

    def penetration(self, qpos: torch.Tensor) -> torch.Tensor:
        """[nworld] deepest contact penetration (m, >= 0) of each world posed at ``qpos`` [nworld, nq]; inf for a
        world whose ``qpos`` is not finite (no pose, so never taken for free of contact).

        May overwrite the worlds' positions; call between actions only.
        """
        if not isinstance(qpos, torch.Tensor) or tuple(qpos.shape) != (self.nworld, self.task.nq):
            found = list(qpos.shape) if isinstance(qpos, torch.Tensor) else type(qpos).__name__
            raise ValueError(f"qpos has shape {found}, expected [{self.nworld}, {self.task.nq}]")
        posed = qpos.to(self.device)
        finite = posed.isfinite().all(dim=1)
        depth = self._penetration(torch.where(finite[:, None], posed, self.task.start_qpos.to(posed)))
        return torch.where(finite, depth, torch.inf)

    @abstractmethod
    def _penetration(self, qpos: torch.Tensor) -> torch.Tensor:
        """``penetration`` of checked, finite ``qpos`` [nworld, nq] on the simulator's device."""

    @abstractmethod
    def snapshot(self) -> TensorDict:
        """Everything needed to resume the worlds mid-action exactly (copies), TensorDict [nworld]."""

    @abstractmethod
    def restore(self, snapshot: TensorDict) -> None:
        """Put the worlds back exactly as ``snapshot`` (of a simulator of the same backend) recorded them."""

    # ------------------------------------------------------------------------- checks
    def _check_state(self, state: TensorDict, n: int) -> None:
        expected = {"qpos": self.task.nq, "qvel": self.task.nv, "act": self.task.mj_model.na, "setpoint": self.task.nu}
        for key, width in expected.items():
            if key not in state.keys():
                raise KeyError(f"state is missing {key!r} (needs {sorted(expected)})")
            shape = tuple(state[key].shape)
            if shape != (n, width):
                raise ValueError(f"state[{key!r}] has shape {list(shape)}, expected [{n}, {width}]")

    def _check_k(
        self, k: torch.Tensor | int, k_max: int | None, mask: torch.Tensor | None = None
    ) -> tuple[torch.Tensor, int]:
        """``k`` as an int tensor [nworld] with every value (of the ``mask`` rows) in [1, k_max], and ``k_max``.

        ``k_max`` (a caller's bound on ``k``, which saves a device sync) must lie in [1, max_action_steps]. A ``k``
        on the CPU is checked against it too (cheap); on CUDA the bound is trusted. A ``k`` above it left worlds
        unfinished and returned their previous end states; one of 0 ended at once, with the previous end state.
        """
        n, limit = self.nworld, self.max_action_steps
        if k_max is not None and (isinstance(k_max, bool) or not isinstance(k_max, int | np.integer)):
            raise ValueError(f"k_max must be an integer in [1, {limit}], got {k_max!r}")
        if isinstance(k, int | np.integer) and not isinstance(k, bool):
            if not 1 <= k <= limit:
                raise ValueError(f"k must lie in [1, {limit}], got {k}")
            k_max = int(k)
            k = torch.full((n,), k_max, dtype=torch.int32, device=self.device)
        elif not isinstance(k, torch.Tensor):
            raise ValueError(f"k must be an int or an int tensor of shape [{n}], got {type(k).__name__} {k!r}")
        elif tuple(k.shape) != (n,) or k.dtype.is_floating_point or k.dtype.is_complex or k.dtype == torch.bool:
            raise ValueError(f"k must be an int tensor of shape [{n}], got {k.dtype} {list(k.shape)}")
        if k_max is not None and not 1 <= k_max <= limit:
            raise ValueError(f"k_max must lie in [1, {limit}], got {k_max}")
        if k_max is None or k.device.type == "cpu":
            values = k if mask is None else k[mask.to(k.device)]
            if values.numel():
                k_min, k_top = (int(v) for v in torch.aminmax(values))
                bound = limit if k_max is None else k_max
                if k_min < 1 or k_top > bound:
                    raise ValueError(f"k must lie in [1, {bound}], got [{k_min}, {k_top}]")
                k_max = k_top if k_max is None else k_max
            elif k_max is None:
                k_max = 1
        return k, int(k_max)

    def _check_snapshot(self, snapshot: TensorDict, keys: tuple[str, ...]) -> None:
        if snapshot.batch_size != torch.Size([self.nworld]):
            raise ValueError(f"snapshot is for {list(snapshot.batch_size)} worlds, this sim has {self.nworld}")
        if set(snapshot.keys()) != set(keys):
            raise ValueError(
                f"snapshot keys {sorted(snapshot.keys())} are not those of a {self.backend} simulator "
                f"({sorted(keys)}): continue with the backend that saved it (backend=warp or backend=mujoco)"
            )
        # every world's action: k in [1, max_action_steps] base steps of control_steps reference updates, of which
        # count are done (or all three 0: never started); else restored worlds never finish, or index past the
        # recorded steps
        k, total, count = (snapshot[key].long() for key in ("action_steps", "control_total", "control_count"))
        started = (k >= 1) & (k <= self.max_action_steps) & (total == k * self.task.control_steps)
        fresh = (k == 0) & (total == 0)
        bad = torch.nonzero(~((started | fresh) & (count >= 0) & (count <= total))).flatten()
        if bad.numel():
            w = int(bad[0])
            raise ValueError(
                f"snapshot world {w}: action_steps {int(k[w])}, control_total {int(total[w])}, control_count "
                f"{int(count[w])} are no action of 1..{self.max_action_steps} base steps of "
                f"{self.task.control_steps} updates"
            )
