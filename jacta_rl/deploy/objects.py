"""Object poses from a motion-capture bridge over UDP, with tangent-space velocities when none are sent."""

from __future__ import annotations

import json
import math
import socket
import threading
import time

import mujoco
import numpy as np
import torch

from jacta_rl.deploy.deployment import Deployment
from jacta_rl.deploy.errors import DeployError
from jacta_rl.deploy.twin import ObjectState
from jacta_warp.state import quat_conjugate, quat_multiply, quat_to_rotvec


def tangent_difference(joint_type: int, q: np.ndarray, q0: np.ndarray) -> np.ndarray:
    """q ⊖ q0 of one joint (free: position, then body-frame rotation vector; ball: rotation vector)."""
    if joint_type not in (int(mujoco.mjtJoint.mjJNT_FREE), int(mujoco.mjtJoint.mjJNT_BALL)):
        return q - q0
    split = 3 if joint_type == int(mujoco.mjtJoint.mjJNT_FREE) else 0
    quat, quat0 = torch.from_numpy(q[split:]), torch.from_numpy(q0[split:])
    rotation = quat_to_rotvec(quat_multiply(quat_conjugate(quat0), quat)).numpy()
    return np.concatenate((q[:split] - q0[:split], rotation))


class UdpObjects:
    """Object poses from a motion-capture bridge: UDP datagrams of JSON
    ``{"qpos": {"<object joint>": [...]}, "qvel": {"<object joint>": [...]}}`` (qvel optional: then
    the tangent-space difference of the last two poses over their arrival times)."""

    def __init__(self, dep: Deployment, address: str):
        host, _, port = address.removeprefix("udp://").rpartition(":")
        self.dep = dep
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind((host or "0.0.0.0", int(port)))
        self.sock.settimeout(0.05)
        self.address = self.sock.getsockname()
        self._latest: dict[str, tuple[np.ndarray, np.ndarray | None, float]] = {}
        self._previous: dict[str, tuple[np.ndarray, float]] = {}
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._errors: list[str] = []
        layout, m = dep.task.layout, dep.task.mj_model
        self._widths = {}
        for name in dep.task.spec.object_joints:
            j = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, name)
            self._widths[name] = (layout.qpos_of(j).size, layout.dofs_of(j).size, int(m.jnt_type[j]))
        self._thread = threading.Thread(target=self._receive, daemon=True)
        self._thread.start()

    def _receive(self) -> None:
        while not self._stop.is_set():
            try:
                packet, _ = self.sock.recvfrom(65536)
            except (TimeoutError, OSError):
                continue
            now = time.perf_counter()
            try:
                message = json.loads(packet)
                for name, q in message["qpos"].items():
                    if name not in self._widths:
                        continue
                    nq, nv, _ = self._widths[name]
                    q = np.asarray(q, dtype=np.float64).reshape(nq)
                    v = message.get("qvel", {}).get(name)
                    v = None if v is None else np.asarray(v, dtype=np.float64).reshape(nv)
                    with self._lock:
                        if name in self._latest:
                            self._previous[name] = self._latest[name][0], self._latest[name][2]
                        self._latest[name] = (q, v, now)
            except (ValueError, KeyError, TypeError, AttributeError) as err:
                with self._lock:
                    self._errors.append(f"bad object packet: {err}")

    def _velocity(self, name: str, q: np.ndarray, t: float) -> np.ndarray:
        _, nv, jtype = self._widths[name]
        if name not in self._previous or self._previous[name][1] >= t:
            return np.zeros(nv)
        q0, t0 = self._previous[name]
        return tangent_difference(jtype, q, q0) / (t - t0)

    def objects(self) -> ObjectState:
        with self._lock:
            if self._errors:
                raise DeployError(self._errors[-1])
            missing = [n for n in self._widths if n not in self._latest]
            if missing:
                return ObjectState({}, {}, -math.inf)
            qpos, qvel, oldest = {}, {}, math.inf
            for name, (q, v, t) in self._latest.items():
                qpos[name] = q
                qvel[name] = v if v is not None else self._velocity(name, q, t)
                oldest = min(oldest, t)
            return ObjectState(qpos, qvel, oldest)

    def close(self) -> None:
        self._stop.set()
        self._thread.join()
        self.sock.close()
