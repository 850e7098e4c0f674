"""jacta-warp: the Jacta manipulation planner on batched MuJoCo Warp simulation.

from jacta_warp import load_task, make_sim
task = load_task("box_push")
sim = make_sim(task, nworld=1024, device="cuda")         # or device="cpu" (MuJoCo's C rollout there)
out = sim.rollout(sim.default_state(), action, k)        # action [1024, nu], k [1024]
"""

from jacta_warp.backends import make_sim
from jacta_warp.mujoco_sim import MujocoSim
from jacta_warp.sim import BatchedSim
from jacta_warp.simulator import Simulator, start_state
from jacta_warp.task import Task, available_tasks, load_task

__all__ = ["BatchedSim", "MujocoSim", "Simulator", "Task", "available_tasks", "load_task", "make_sim", "start_state"]
