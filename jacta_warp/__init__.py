"""jacta-warp: the Jacta manipulation planner on batched MuJoCo Warp simulation.

from jacta_warp import load_task, BatchedSim
task = load_task("box_push")
sim = BatchedSim(task, nworld=1024, device="cuda")        # or "cpu"
out = sim.rollout(sim.default_state(), action, k)        # action [1024, nu], k [1024]
"""

from jacta_warp.sim import BatchedSim, start_state
from jacta_warp.task import Task, available_tasks, load_task

__all__ = ["BatchedSim", "Task", "available_tasks", "load_task", "start_state"]
