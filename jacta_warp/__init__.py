"""jacta-warp: the Jacta manipulation planner on batched MuJoCo Warp simulation.

from jacta_warp import load_task, make_sim
task = load_task("box_push")
sim = make_sim(task, nworld=1024, device="cuda")         # or device="cpu" (MuJoCo's C rollout there)
out = sim.rollout(sim.default_state(), action, k)        # action [1024, nu], k [1024]
"""

from typing import TYPE_CHECKING

from jacta_warp.backends import make_sim
from jacta_warp.mujoco_sim import MujocoSim
from jacta_warp.simulator import Simulator, start_state
from jacta_warp.task import Task, available_tasks, load_task

if TYPE_CHECKING:
    from jacta_warp.sim import BatchedSim

__all__ = ["BatchedSim", "MujocoSim", "Simulator", "Task", "available_tasks", "load_task", "make_sim", "start_state"]


def __getattr__(name: str):
    """``BatchedSim`` is imported on first use: warp and MuJoCo Warp take about a third of the package's import
    time, and a CPU run on the mujoco backend never needs them."""
    if name == "BatchedSim":
        from jacta_warp.sim import BatchedSim

        return BatchedSim
    raise AttributeError(f"module 'jacta_warp' has no attribute {name!r}")
