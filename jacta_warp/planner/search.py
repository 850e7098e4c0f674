"""The batched Jacta search (paper Alg. 1 and 2) with continuous batching of extensions.

Layout: ``n_trees`` trees x ``batch_per_tree`` slots; each slot runs one extension chain at a time in
P = 1 + nu simulator worlds (the nominal action and its finite-difference perturbations, so every
new node carries the Jacobian of the action that created it). One ``tick`` advances every world by
one base action step; slots whose action has ended append their node, then either continue their
chain from it or select a new node, and start their next action at once, so no world waits for a
longer action elsewhere in the batch.

The paper's sequential updates become per-tree batched ones: a new best node in a tick sets
β = β_max and pulls n_e towards its chain position; every chain that ends without a new best node
decays β by 0.99 (floored at β_min) and moves n_e 0.05 towards n_e,max.
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import torch
from tensordict import TensorDict

from jacta_warp.backends import make_sim
from jacta_warp.config import parse
from jacta_warp.files import DataFileError, check_layout, load_tensordict, read_json, replace_folder, save_tensordict
from jacta_warp.jacobian import expand_for_jacobian, jacobian_from_rollout, worlds_per_node
from jacta_warp.planner import actions as A
from jacta_warp.planner.config import PlannerConfig, config_dict
from jacta_warp.planner.goals import GoalSampler
from jacta_warp.planner.rewards import node_rewards, weighted_distance
from jacta_warp.planner.selection import select_nodes
from jacta_warp.planner.tree import Tree
from jacta_warp.simulator import resolve_device, state_at
from jacta_warp.state import state_difference
from jacta_warp.task import Task

_TREE_STATE = ("beta", "n_e", "goal_qpos", "goal_qvel", "goals_used", "chains_on_goal", "best_reward")
_TREE_STATE += ("best_node", "best_task_distance", "best_task_node", "goal_action_fallbacks")
_SLOT_STATE = ("slot_node", "chain_left", "chain_pos", "chain_improved", "slot_action", "slot_direction", "slot_k")
_SLOT_STATE += ("slot_type",)


@dataclass
class SearchStatus:
    """Host-side summary after a tick."""

    nodes: torch.Tensor
    """[n_trees] nodes in each tree."""
    progress: torch.Tensor
    """[n_trees] search progress 1 - d(best, s_task) / d(s_0, s_task)."""
    done: bool
    reason: str
    seconds: float = 0.0
    """Search seconds (the largest over searches that stop together, see ``Search.status``)."""
    interrupted: bool = False
    """A stop was requested (``Search.run``'s ``stop``, in any of the searches that stop together)."""


class Search:
    """A batched search over ``config.n_trees`` trees of one task."""

    def __init__(self, task: Task, config: PlannerConfig):
        self._setup(task, config)
        self.tree = Tree.empty(task, config.n_trees, config.capacity, self.device)
        self.generator.manual_seed(config.seed)
        self.ticks = 0
        self.seconds = 0.0
        self.history: list[tuple[int, float, list[int], list[float]]] = []
        """(tick, search seconds, nodes per tree, progress per tree) after every tick."""
        self.goal_log: list[dict] = []
        """Per goal switch: the goal and the node closest to it when it was replaced (demo_mode per_goal)."""
        for name, value in self._initial_state().items():
            setattr(self, name, value)
        self._add_roots()

    def _setup(self, task: Task, config: PlannerConfig) -> None:
        """What a fresh and a loaded search share: simulator, goal sampler, constants."""
        self.device = resolve_device(config.device)
        self.task = task = task.to(self.device)
        self.config = config
        t, s = config.n_trees, config.batch_per_tree
        p_a = config.action_distribution or task.spec.planner.action_distribution
        self.proximity_weight = task.spec.proximity.weight * config.proximity_scale
        """Q_p = proximity_weight I: the task's weight times config.proximity_scale."""
        self.reachability_weight = task.spec.reachability_weight * config.reachability_scale
        """q_m: the task's weight times config.reachability_scale."""
        self.with_jacobians = bool(self.reachability_weight > 0 or p_a[A.PROXIMITY] > 0 or p_a[A.GOAL_DIRECTED] > 0)
        """Jacobians are simulated only if the reachability reward or a gradient-based action uses them."""
        self.worlds_per_slot = worlds_per_node(task.nu, centred=False) if self.with_jacobians else 1
        n_worlds = t * s * self.worlds_per_slot
        self.sim = make_sim(task, n_worlds, self.device, config.backend, max_action_steps=config.k_max)
        # goals only change (and need sampling with a collision check) when b_g < 1 or per-goal demos are kept
        sampled = config.goal_bias < 1.0 or config.demo_mode == "per_goal"
        self.goals = (
            GoalSampler(task, t, config.goal_candidates, config.max_goal_penetration, self.device, config.backend)
            if sampled
            else None
        )
        # the task goal per tree: the nominal goal, or a draw of the task's goal distribution that depends only
        # on the task and config.seed (so a loaded search gets the same goals again)
        self.task_goal_qpos, self.task_goal_qvel = task.sample_goals(t, task.goal_generator(config.seed, self.device))
        """[T, nq], [T, nv] the task goal per tree (progress is measured against it; demos are conditioned on it)."""
        # the start per tree likewise: the nominal start, or a draw of the task's start distribution
        self.start_qpos, self.start_qvel = task.sample_starts(t, task.start_generator(config.seed, self.device))
        """[T, nq], [T, nv] the start state per tree (its root holds still there for one action)."""
        self.generator = torch.Generator(self.device)
        self._alpha_max = task.action_magnitude.to(self.device)
        self._p_a = torch.tensor(p_a, device=self.device)
        self._q = task.distance_weights.to(self.device)
        self.start_distance = weighted_distance(
            task, self.start_qpos, self.start_qvel, self.task_goal_qpos, self.task_goal_qvel
        )
        """[T] d(s_0, s_task) per tree."""
        if not bool((self.start_distance > 0).all()):
            raise ValueError(f"task {task.name}: a tree's start state already is its goal (distance 0)")

    def _initial_state(self) -> dict[str, torch.Tensor]:
        """The per-tree (``_TREE_STATE``) and per-slot (``_SLOT_STATE``) state of a fresh search; a loaded
        search's state must have these shapes and dtypes."""
        t, s, nu, dev = self.config.n_trees, self.config.batch_per_tree, self.task.nu, self.device
        i64 = torch.int64
        return {
            "beta": torch.full((t,), self.config.beta_max, device=dev),
            "n_e": torch.full((t,), float(self.config.fixed_extension_horizon or 1), device=dev),
            "goal_qpos": self.task_goal_qpos.clone(),
            "goal_qvel": self.task_goal_qvel.clone(),
            "goals_used": torch.zeros(t, dtype=i64, device=dev),
            # [T] chains started (goal_switch_after extensions: nodes added) since the tree's goal was set
            "chains_on_goal": torch.zeros(t, dtype=i64, device=dev),
            "best_reward": torch.full((t,), -torch.inf, device=dev),
            "best_node": torch.zeros(t, dtype=i64, device=dev),
            "best_task_distance": torch.full((t,), torch.inf, device=dev),
            "best_task_node": torch.zeros(t, dtype=i64, device=dev),
            # [T] goal-directed draws without a goal direction: the one-step solve failed (singular or non-finite;
            # taken as random) or its optimum has no direction (taken at α_max in a random direction)
            "goal_action_fallbacks": torch.zeros(t, dtype=i64, device=dev),
            "slot_node": torch.zeros(t, s, dtype=i64, device=dev),
            "chain_left": torch.zeros(t, s, dtype=i64, device=dev),
            "chain_pos": torch.zeros(t, s, dtype=i64, device=dev),
            "chain_improved": torch.zeros(t, s, dtype=torch.bool, device=dev),
            "slot_action": torch.zeros(t, s, nu, device=dev),
            "slot_direction": torch.zeros(t, s, nu, device=dev),
            "slot_k": torch.ones(t, s, dtype=i64, device=dev),
            "slot_type": torch.zeros(t, s, dtype=i64, device=dev),
        }

    # ------------------------------------------------------------------------- setup
    def _add_roots(self) -> None:
        """Root nodes: each tree's start state, with the Jacobian of holding still for one action."""
        t, s = self.config.n_trees, self.config.batch_per_tree
        n_slots = t * s
        root = state_at(
            self.task, self.start_qpos.repeat_interleave(s, dim=0), self.start_qvel.repeat_interleave(s, dim=0)
        )
        zero = torch.zeros(n_slots, self.task.nu, device=self.device)
        one = torch.ones(n_slots, dtype=torch.int64, device=self.device)
        states, actions, ks = self._expand(root, zero, one)
        result = self.sim.rollout(states, actions, ks, k_max=1)
        jac = self._differences(result).reshape(t, s)[:, :1]
        base = root.reshape(t, s)[:, :1]
        nodes = self._new_nodes(base, jac, base["setpoint"], torch.zeros_like(jac["valid"], dtype=torch.int64) - 1)
        nodes["valid"] = torch.ones_like(nodes["valid"])
        mask = torch.ones(t, 1, dtype=torch.bool, device=self.device)
        index = self.tree.append(nodes, mask)
        self._update_bests(nodes, index, mask)
        # every slot is idle: the first tick selects nodes for all of them
        self._launch(torch.ones(t, s, dtype=torch.bool, device=self.device))

    def _expand(self, state: TensorDict, action: torch.Tensor, k: torch.Tensor):
        """Worlds for nodes [N]: with their perturbation worlds when Jacobians are needed."""
        if self.with_jacobians:
            return expand_for_jacobian(state, action, k, self.config.jacobian_eps)
        return state, action, k

    def _differences(self, result: TensorDict) -> TensorDict:
        """Per node [N]: end state, sensors, validity, and B / dsensor (zeros without Jacobians)."""
        if self.with_jacobians:
            return jacobian_from_rollout(self.task, result, self.task.nu, self.config.jacobian_eps)
        n, nv, nu, ns = result.batch_size[0], self.task.nv, self.task.nu, self.task.n_sensors
        out = result.select("qpos", "qvel", "sensor", "valid")
        out["B"] = torch.zeros(n, 2 * nv, nu, device=self.device)
        out["dsensor"] = torch.zeros(n, ns, nu, device=self.device)
        return out

    def score(self, qpos, qvel, sensor, jacobian) -> dict[str, torch.Tensor]:
        """Reward terms of nodes [T, S] (any S) for each tree's current goal."""
        return node_rewards(
            self.task,
            qpos,
            qvel,
            sensor,
            jacobian,
            self.goal_qpos[:, None],
            self.goal_qvel[:, None],
            mu=self.config.reachability_regularization,
            m_min=self.config.reachability_min,
            proximity_weight=self.proximity_weight,
            reachability_weight=self.reachability_weight,
        )

    def _new_nodes(self, base: TensorDict, jac: TensorDict, setpoint: torch.Tensor, parent: torch.Tensor) -> TensorDict:
        """Node entries [T, S] from end states (``jac`` of jacobian_from_rollout) and the slots' actions."""
        shape = parent.shape
        rewards = self.score(jac["qpos"], jac["qvel"], jac["sensor"], jac["B"])
        task_distance = weighted_distance(
            self.task, jac["qpos"], jac["qvel"], self.task_goal_qpos[:, None], self.task_goal_qvel[:, None]
        )
        parent_depth = self.tree.data["depth"].gather(1, parent.clamp_min(0))
        fields = {
            "qpos": jac["qpos"],
            "qvel": jac["qvel"],
            "act": base["act"],
            "setpoint": setpoint,
            "action": self.slot_action[:, : shape[1]],
            "direction": self.slot_direction[:, : shape[1]],
            "k": self.slot_k[:, : shape[1]],
            "action_type": self.slot_type[:, : shape[1]],
            "parent": parent,
            "depth": torch.where(parent >= 0, parent_depth + 1, 0),
            "task_distance": task_distance,
            "sensor": jac["sensor"],
            "jacobian": jac["B"],
            "dsensor": jac["dsensor"],
            # a node whose object left the task's object_bounds (a cube dropped off the hand) is as invalid as one
            # that blew up: it is never selected and never counts as progress
            "valid": jac["valid"] & self.task.object_inside(jac["qpos"]),
            **rewards,
        }
        return TensorDict(fields, batch_size=list(shape), device=self.device)

    # ------------------------------------------------------------------------- one tick
    def tick(self) -> None:
        """Advance every world one base step; harvest finished actions and start new ones."""
        t, s, p = self.config.n_trees, self.config.batch_per_tree, self.worlds_per_slot
        self.sim.advance()
        done = self.sim.finished().view(t, s, p)[..., 0]
        end = self.sim.end_state()
        jac = self._differences(end).reshape(t, s)
        nominal = end.reshape(t, s, p)[:, :, 0]
        nodes = self._new_nodes(nominal, jac, nominal["setpoint"], self.slot_node)
        index = self.tree.append(nodes, done)
        improved = self._update_bests(nodes, index, done)
        self._update_search_parameters(done, improved, nodes["valid"])
        if self.config.goal_switch_after == "extensions":
            self.chains_on_goal += (done & (index < self.tree.capacity)).sum(dim=1)
        self.slot_node = torch.where(done, index, self.slot_node)
        self._launch(done)
        self.ticks += 1

    def _update_bests(self, nodes: TensorDict, index: torch.Tensor, added: torch.Tensor) -> torch.Tensor:
        """Track the best node per tree for the current goal and for the task goal; [T, S] improved."""
        ok = added & nodes["valid"] & (index < self.tree.capacity)
        reward = torch.where(ok, nodes["reward"], -torch.inf)
        best_new, where = reward.max(dim=1)
        improved_tree = best_new > self.best_reward
        improved = ok & improved_tree[:, None] & (torch.arange(reward.shape[1], device=self.device) == where[:, None])
        self.best_node = torch.where(improved_tree, index.gather(1, where[:, None])[:, 0], self.best_node)
        self.best_reward = torch.maximum(self.best_reward, best_new)
        distance = torch.where(ok, nodes["task_distance"], torch.inf)
        best_d, where_d = distance.min(dim=1)
        closer = best_d < self.best_task_distance
        self.best_task_node = torch.where(closer, index.gather(1, where_d[:, None])[:, 0], self.best_task_node)
        self.best_task_distance = torch.minimum(self.best_task_distance, best_d)
        return improved

    def _update_search_parameters(self, done: torch.Tensor, improved: torch.Tensor, valid: torch.Tensor) -> None:
        """Alg. 2, batched per tree (see the module docstring)."""
        cfg = self.config
        self.chain_pos = torch.where(done, self.chain_pos + 1, self.chain_pos)
        self.chain_left = torch.where(done, self.chain_left - 1, self.chain_left)
        self.chain_left = torch.where(done & ~valid, 0, self.chain_left)  # no chain continues from a failed node
        improved_tree = improved.any(dim=1)
        position = (self.chain_pos * improved).sum(dim=1).float()
        varying = cfg.fixed_extension_horizon is None
        self.beta = torch.where(improved_tree, torch.full_like(self.beta, cfg.beta_max), self.beta)
        self.n_e = torch.where(improved_tree & varying, 0.95 * self.n_e + 0.05 * (position + 1), self.n_e)
        self.chain_improved = self.chain_improved | improved
        ended_flat = done & (self.chain_left <= 0) & ~self.chain_improved
        ended = ended_flat.sum(dim=1)
        self.beta = torch.maximum(self.beta * 0.99 ** ended.float(), torch.full_like(self.beta, cfg.beta_min))
        if varying:
            self.n_e = torch.clamp(self.n_e + 0.05 * ended.float(), max=cfg.extension_horizon_max)

    def _launch(self, idle: torch.Tensor) -> None:
        """Start the next action in every idle slot [T, S]: continue its chain or select a new node."""
        cfg = self.config
        t, s, p = cfg.n_trees, cfg.batch_per_tree, self.worlds_per_slot
        fresh = idle & (self.chain_left <= 0)
        self._switch_goals()
        selected = select_nodes(self.tree.selectable_rewards(), self.beta, s, self.generator)
        self.slot_node = torch.where(fresh, selected, self.slot_node)
        if cfg.fixed_extension_horizon is not None:
            horizon = torch.full((t, s), cfg.fixed_extension_horizon, dtype=torch.int64, device=self.device)
        else:
            horizon = torch.round(self.n_e).long().clamp_min(1)[:, None].expand(t, s)
        self.chain_left = torch.where(fresh, horizon, self.chain_left)
        self.chain_pos = torch.where(fresh, 0, self.chain_pos)
        self.chain_improved = torch.where(fresh, False, self.chain_improved)
        node = self.tree.gather(self.slot_node)
        action, direction, kind, fallback = self._actions(node)
        self.goal_action_fallbacks += (idle & fallback).sum(dim=1)
        k = torch.randint(1, cfg.k_max + 1, (t, s), generator=self.generator, device=self.device)
        self.slot_action = torch.where(idle[..., None], action, self.slot_action)
        self.slot_direction = torch.where(idle[..., None], direction, self.slot_direction)
        self.slot_k = torch.where(idle, k, self.slot_k)
        self.slot_type = torch.where(idle, kind, self.slot_type)
        flat = node.select("qpos", "qvel", "act", "setpoint").reshape(t * s)
        states, actions, ks = self._expand(flat, self.slot_action.reshape(t * s, -1), self.slot_k.reshape(-1))
        mask = idle.reshape(t * s, 1).expand(t * s, p).reshape(-1)
        self.sim.start(states, actions, ks, mask)
        if cfg.goal_switch_after == "chains":
            self.chains_on_goal += fresh.sum(dim=1)

    def _actions(self, node: TensorDict) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor]:
        """Action [T, S, nu], direction [T, S, nu], type and goal-directed fallback [T, S] for each slot's node,
        by p_a. A goal-directed draw whose solve fails (see ``goal_directed_action``) becomes a random action; one
        whose optimum has no direction (``goal_direction``: no rank towards the goal, e.g. a pusher out of
        contact) keeps the full magnitude α_max in a random direction. The fallback flag marks both."""
        shape = tuple(node.batch_size)
        gen, alpha = self.generator, self._alpha_max
        kind = A.sample_types(self._p_a, shape, gen)
        random_dir = A.random_directions(shape, self.task.nu, gen)
        magnitude = A.random_magnitudes(alpha, shape, gen)
        cont_dir, cont_ok = A.normalize(node["direction"])
        prox_dir, prox_ok = A.proximity_direction(node["dsensor"], node["sensor"])
        offset = state_difference(
            self.task.layout, node["qpos"], node["qvel"], self.goal_qpos[:, None], self.goal_qvel[:, None]
        )
        goal_action, solved = A.goal_directed_action(
            node["jacobian"], offset, node["action"], self._q, self.config.goal_action_regularization
        )
        goal_dir, goal_ok = A.goal_direction(goal_action, alpha)
        fallback = (kind == A.GOAL_DIRECTED) & ~solved
        kind = torch.where(fallback, A.RANDOM, kind)
        direction = random_dir
        for code, cand, ok in (
            (A.CONTINUATION, cont_dir, cont_ok),
            (A.PROXIMITY, prox_dir, prox_ok),
            (A.GOAL_DIRECTED, goal_dir, goal_ok),
        ):
            use = (kind == code) & ok
            direction = torch.where(use[..., None], cand, direction)
        magnitude = torch.where((kind == A.GOAL_DIRECTED)[..., None], alpha.expand_as(magnitude), magnitude)
        action = torch.clamp(direction * magnitude, -alpha, alpha)
        return action, direction, kind, fallback | ((kind == A.GOAL_DIRECTED) & ~goal_ok)

    def _switch_goals(self) -> None:
        """After n_i chains on a goal, sample the tree's next one (the task goal after n_g goals)."""
        cfg = self.config
        if self.goals is None:
            return  # every goal is the task goal: nothing changes
        switch = self.chains_on_goal >= cfg.iterations_per_goal
        switch_host = switch.cpu()
        if not bool(switch_host.any()):
            return
        if cfg.demo_mode == "per_goal":
            closest = self._closest_to_goal()
            for tree in torch.nonzero(switch_host).flatten().tolist():
                self.goal_log.append(
                    {
                        "tree": tree,
                        "goal_qpos": self.goal_qpos[tree].tolist(),
                        "goal_qvel": self.goal_qvel[tree].tolist(),
                        "node": int(closest[tree]),
                    }
                )
        new_qpos, new_qvel = self.goals.sample(
            cfg.goal_bias, self.generator, (self.task_goal_qpos, self.task_goal_qvel)
        )
        exhausted = (self.goals_used + 1 >= cfg.n_goals)[:, None]
        new_qpos = torch.where(exhausted, self.task_goal_qpos, new_qpos)
        new_qvel = torch.where(exhausted, self.task_goal_qvel, new_qvel)
        self.goal_qpos = torch.where(switch[:, None], new_qpos, self.goal_qpos)
        self.goal_qvel = torch.where(switch[:, None], new_qvel, self.goal_qvel)
        self.goals_used = torch.where(switch, self.goals_used + 1, self.goals_used)
        self.chains_on_goal = torch.where(switch, 0, self.chains_on_goal)
        self._rescore(switch)

    def _closest_to_goal(self) -> torch.Tensor:
        """[T] node of each tree closest (weighted distance) to its current goal."""
        data = self.tree.data
        d = weighted_distance(self.task, data["qpos"], data["qvel"], self.goal_qpos[:, None], self.goal_qvel[:, None])
        d = torch.where(self.tree.in_use() & data["valid"], d, torch.inf)
        return d.argmin(dim=1)

    def _rescore(self, trees: torch.Tensor) -> None:
        """Recompute every node's reward in the selected trees [T] bool for their new goal."""
        data = self.tree.data
        rewards = self.score(data["qpos"], data["qvel"], data["sensor"], data["jacobian"])
        for key, value in rewards.items():
            data[key] = torch.where(trees[:, None], value, data[key])
        best = self.tree.selectable_rewards().max(dim=1)
        self.best_reward = torch.where(trees, best.values, self.best_reward)
        self.best_node = torch.where(trees, best.indices, self.best_node)

    # ------------------------------------------------------------------------- driving
    def progress(self) -> torch.Tensor:
        """[T] search progress 1 - d(best, s_task) / d(s_0, s_task) (paper Sec. 5 A)."""
        return 1.0 - self.best_task_distance / self.start_distance

    def status(
        self, combine: Callable[[torch.Tensor], torch.Tensor] | None = None, stop_requested: bool = False
    ) -> SearchStatus:
        """One host sync: node counts, progress and whether a budget, the threshold or a stop request
        is reached.

        ``combine`` maps this search's stop flags [4] float64 (a tree below the progress threshold,
        a tree at its node budget, search seconds, a stop request) to their maxima over several
        searches that stop together (an all-reduce MAX over processes), so the budgets and a stop
        request apply to all their trees at once.
        """
        nodes, progress = self.tree.count.cpu(), self.progress().cpu()
        cfg = self.config
        below = not bool((progress >= cfg.progress_threshold).all())
        full = bool((nodes >= min(cfg.max_nodes, cfg.capacity)).any())
        flags = torch.tensor([below, full, self.seconds, stop_requested], dtype=torch.float64)
        if combine is not None:
            flags = combine(flags)
        reason = ""
        if not flags[0]:
            reason = "progress threshold"
        elif flags[1]:
            reason = "node budget"
        elif float(flags[2]) >= cfg.max_seconds:
            reason = "time budget"
        elif flags[3]:
            reason = "interrupted"
        return SearchStatus(
            nodes=nodes,
            progress=progress,
            done=bool(reason),
            reason=reason,
            seconds=float(flags[2]),
            interrupted=bool(flags[3]),
        )

    def run(
        self,
        progress_bar: bool = True,
        callback: Callable[[Search, SearchStatus], None] | None = None,
        combine: Callable[[torch.Tensor], torch.Tensor] | None = None,
        stop: Callable[[], bool] | None = None,
    ) -> SearchStatus:
        """Tick until a budget or the progress threshold is reached, or ``stop()`` (polled after every
        tick, e.g. a Ctrl-C flag) turns true (``combine``: see ``status``); returns the final status.
        ``callback(search, status)`` runs after every tick, between ticks (where a snapshot is exact)."""
        from tqdm import tqdm

        requested = stop if stop is not None else lambda: False
        status = self.status(combine, requested())
        bar = tqdm(total=self.config.max_nodes * self.config.n_trees, unit="node", disable=not progress_bar)
        bar.update(int(status.nodes.sum()))
        while not status.done:
            start = time.perf_counter()
            self.tick()
            status = self.status(combine, requested())
            self.seconds += time.perf_counter() - start
            self.history.append((self.ticks, self.seconds, status.nodes.tolist(), status.progress.tolist()))
            bar.update(int(status.nodes.sum()) - bar.n)
            bar.set_postfix(best=f"{float(status.progress.max()):.3f}", median=f"{float(status.progress.median()):.3f}")
            if callback is not None:
                callback(self, status)
        bar.close()
        return status

    def node_counts(self) -> tuple[int, int, int]:
        """Nodes the search added beyond the roots: all of them, the valid ones, the valid ones with a finite
        reward (one host sync)."""
        added = self.tree.in_use()
        added[:, 0] = False
        valid = added & self.tree.data["valid"]
        finite = valid & self.tree.data["reward"].isfinite()
        return int(added.sum()), int(valid.sum()), int(finite.sum())

    # ------------------------------------------------------------------------- persistence
    def snapshot(self) -> tuple[TensorDict, dict]:
        """What ``save`` writes: tensors (``tree``, ``state`` with the random state, ``sim`` in-flight
        worlds) and JSON-able metadata; ``Search.write`` puts them on disk."""
        state = {name: getattr(self, name) for name in (*_TREE_STATE, *_SLOT_STATE)}
        state["generator"] = self.generator.get_state()
        tensors = TensorDict(
            {
                "tree": TensorDict({"nodes": self.tree.data, "count": self.tree.count}, batch_size=[]),
                "state": TensorDict(state, batch_size=[]),
                "sim": self.sim.snapshot(),
            },
            batch_size=[],
        )
        meta = {
            "task": self.task.name,
            "task_digest": self.task.digest,
            "config": config_dict(self.config),
            "backend": self.sim.backend,
            "ticks": self.ticks,
            "seconds": self.seconds,
            "history": self.history,
            "goal_log": self.goal_log,
        }
        return tensors, meta

    @staticmethod
    def write(path: Path, tensors: TensorDict, meta: dict) -> None:
        """A ``snapshot`` as a search folder (temporary folder, then rename) that ``load`` reads."""
        with replace_folder(path) as tmp:
            tmp.mkdir(parents=True)
            for part in ("tree", "state", "sim"):
                save_tensordict(tensors[part], tmp / part)
            (tmp / "search.json").write_text(json.dumps(meta))

    def save(self, path: Path) -> None:
        """Tree, search state, random state and in-flight worlds, so ``load`` continues exactly."""
        Search.write(path, *self.snapshot())

    @staticmethod
    def load(path: Path, task: Task, config: PlannerConfig | None = None) -> Search:
        """Rebuild a saved search; ``config`` may change budgets, not the batch layout.

        The search must have been made with this very task (its recorded content digest, see
        ``jacta_warp.task_digest``), and every saved tensor must have the layout of ``config`` and the task,
        node counts within the capacity, parents earlier nodes and node indices in use: anything else is a
        ``DataFileError`` (or ``ValueError`` for a config that cannot continue it) naming the file.
        """
        path = Path(path)
        meta = _read_meta(path / "search.json", task)
        saved = meta["config"]
        config = config or parse(PlannerConfig, saved, str(path / "search.json"))
        for key in ("n_trees", "batch_per_tree", "capacity", "k_max", "jacobian_eps"):
            if getattr(config, key) != saved.get(key):
                raise ValueError(
                    f"cannot continue with {key}={getattr(config, key)}: the search in {path} used {saved.get(key)}"
                )
        search = Search.__new__(Search)
        search._setup(task, config)
        grown_on = meta.get("backend", "warp")  # searches saved before there were two backends ran on warp
        if search.sim.backend != grown_on:
            raise ValueError(
                f"the search in {path} was grown on the {grown_on} simulator backend, this one is "
                f"{search.sim.backend}: continue it with backend={grown_on}"
            )
        search.tree = Tree.load(path / "tree", search.device, task)
        if search.tree.n_trees != config.n_trees or search.tree.capacity != config.capacity:
            raise DataFileError(
                path / "tree",
                f"holds {search.tree.n_trees} trees of capacity {search.tree.capacity}, search.json says "
                f"{config.n_trees} of {config.capacity}",
            )
        state = load_tensordict(path / "state")
        expected = {name: (tuple(v.shape), v.dtype) for name, v in search._initial_state().items()}
        if "goal_action_fallbacks" not in state.keys():  # saved before it was counted
            state["goal_action_fallbacks"] = torch.zeros(config.n_trees, dtype=torch.int64)
        check_layout(state, expected, path / "state")
        _check_node_indices(state, search.tree.count.cpu(), config.capacity, path / "state")
        _check_state_values(state, config, path / "state")
        for name in (*_TREE_STATE, *_SLOT_STATE):
            setattr(search, name, state[name].to(search.device))
        try:
            search.generator.set_state(state["generator"].cpu().clone())
        except (KeyError, RuntimeError, TypeError) as err:
            raise DataFileError(path / "state", f"generator: not a random state of this device ({err})") from err
        sim = load_tensordict(path / "sim")
        check_layout(sim, {k: (tuple(v.shape), v.dtype) for k, v in search.sim.snapshot().items()}, path / "sim")
        try:
            search.sim.restore(sim.to(search.device))
        except ValueError as err:
            raise DataFileError(path / "sim", str(err)) from err
        search.ticks, search.seconds = meta["ticks"], meta["seconds"]
        search.history = [tuple(h) for h in meta["history"]]
        search.goal_log = meta["goal_log"]
        for entry in search.goal_log:
            tree, node = entry.get("tree"), entry.get("node")
            if not (isinstance(tree, int) and 0 <= tree < config.n_trees) or not (
                isinstance(node, int) and 0 <= node < int(search.tree.count[tree])
            ):
                raise DataFileError(path / "search.json", f"goal_log entry {entry!r} names no node of the search")
        return search


_META_KEYS = ("task", "task_digest", "config", "ticks", "seconds", "history", "goal_log")


def _read_meta(path: Path, task: Task) -> dict:
    """``search.json``, checked: every key present and typed, saved with ``task`` (name and content digest)."""
    meta = read_json(path)
    if not isinstance(meta, dict):
        raise DataFileError(path, "not a search's metadata (expected a JSON object)")
    missing = [key for key in _META_KEYS if key not in meta]
    if missing == ["task_digest"]:
        raise DataFileError(
            path, "records no task_digest (saved before searches recorded their task): plan it again with this task"
        )
    if missing:
        raise DataFileError(path, f"missing {', '.join(missing)}: not a search saved by jacta-plan")
    if meta["task"] != task.name:
        raise ValueError(f"{path.parent} holds a search of task {meta['task']!r}, not {task.name!r}")
    if meta["task_digest"] != task.digest:
        raise DataFileError(
            path,
            f"was made with other task files than those of {task.name!r} now (content digest "
            f"{str(meta['task_digest'])[:12]}, now {task.digest[:12]}: task.yaml or the scene changed); "
            "continue it with the files it was made with, or plan again",
        )
    number = (int, float)
    ok = {
        "config": isinstance(meta["config"], dict),
        "ticks": type(meta["ticks"]) is int and meta["ticks"] >= 0,
        "seconds": type(meta["seconds"]) in number and math.isfinite(meta["seconds"]) and meta["seconds"] >= 0,
        "history": isinstance(meta["history"], list) and all(_history_row(h) for h in meta["history"]),
        "goal_log": isinstance(meta["goal_log"], list) and all(isinstance(e, dict) for e in meta["goal_log"]),
    }
    bad = [key for key, good in ok.items() if not good]
    if bad:
        raise DataFileError(path, f"{bad[0]}: malformed value {str(meta[bad[0]])[:80]}")
    return meta


def _history_row(row: object) -> bool:
    """A ``Search.history`` row as JSON: [tick, seconds, [nodes per tree], [progress per tree]]."""
    if not (isinstance(row, list) and len(row) == 4):
        return False
    return isinstance(row[2], list) and isinstance(row[3], list) and len(row[2]) == len(row[3])


def _check_node_indices(state: TensorDict, count: torch.Tensor, capacity: int, path: Path) -> None:
    """Best nodes are nodes in use of their tree; slot nodes too, or the scratch column ``capacity``."""
    for name in ("best_node", "best_task_node"):
        index = state[name]
        bad = torch.nonzero((index < 0) | (index >= count)).flatten()
        if bad.numel():
            t = int(bad[0])
            raise DataFileError(path, f"{name}: tree {t} points at node {int(index[t])} of {int(count[t])}")
    slots = state["slot_node"]
    bad = (slots < 0) | ((slots >= count[:, None]) & (slots != capacity))
    if bad.any():
        t, s = (int(i) for i in torch.nonzero(bad)[0])
        raise DataFileError(path, f"slot_node: tree {t} slot {s} points at node {int(slots[t, s])} of {int(count[t])}")


def _check_state_values(state: TensorDict, config: PlannerConfig, path: Path) -> None:
    """The search state's numbers are ones a search reaches: β > 0 and n_e finite (a NaN β made node selection
    index past the tree), goals and slot actions finite, k in [1, k_max], action types and counters in range,
    best reward and distance not NaN."""
    finite = ("beta", "n_e", "goal_qpos", "goal_qvel", "slot_action", "slot_direction")
    ranges = {
        "slot_k": (1, config.k_max),
        "slot_type": (0, len(A.ACTION_TYPES) - 1),
        "goals_used": (0, None),
        "chains_on_goal": (0, None),
        "chain_pos": (0, None),
        "goal_action_fallbacks": (0, None),
    }
    problems = [(name, "not finite") for name in finite if not bool(state[name].isfinite().all())]
    if not bool((state["beta"] > 0).all()):
        problems.append(("beta", "not > 0"))
    problems += [(name, "NaN") for name in ("best_reward", "best_task_distance") if bool(state[name].isnan().any())]
    for name, (low, high) in ranges.items():
        value = state[name]
        if bool((value < low).any()) or (high is not None and bool((value > high).any())):
            problems.append((name, f"outside [{low}, {high if high is not None else 'inf'}]"))
    if problems:
        name, problem = problems[0]
        raise DataFileError(path, f"{name}: {problem} ({state[name].flatten()[:8].tolist()}): not a saved search state")
