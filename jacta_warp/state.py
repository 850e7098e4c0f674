"""Tangent-space arithmetic on MuJoCo states, batched in torch.

``qpos_difference(layout, qpos_to, qpos_from)`` matches ``mujoco.mj_differentiatePos`` with dt = 1:
slide and hinge joints subtract, ball and free joints take the rotation vector of
``quat_from⁻¹ ⊗ quat_to`` (the 3-D orientation difference). ``qpos_integrate`` is its inverse
(``mujoco.mj_integratePos``). Leading batch dimensions are arbitrary; the last one is nq or nv.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import mujoco
import numpy as np
import torch

_FREE = int(mujoco.mjtJoint.mjJNT_FREE)
_BALL = int(mujoco.mjtJoint.mjJNT_BALL)
_MIN_QUAT_NORM = 1e-15
"""A quaternion shorter than this normalises to the identity (MuJoCo's mjMINVAL)."""
_QPOS_WIDTH = {_FREE: 7, _BALL: 4, int(mujoco.mjtJoint.mjJNT_SLIDE): 1, int(mujoco.mjtJoint.mjJNT_HINGE): 1}
_DOF_WIDTH = {_FREE: 6, _BALL: 3, int(mujoco.mjtJoint.mjJNT_SLIDE): 1, int(mujoco.mjtJoint.mjJNT_HINGE): 1}


@dataclass(frozen=True, eq=False)
class JointLayout:
    """Where each kind of coordinate lives in qpos [nq] and in the tangent space [nv]."""

    nq: int
    nv: int
    jnt_type: np.ndarray
    jnt_qposadr: np.ndarray
    jnt_dofadr: np.ndarray
    linear_qpos: torch.Tensor
    """[n_lin] qpos addresses that subtract plainly (slide, hinge, free-joint position)."""
    linear_dofs: torch.Tensor
    """[n_lin] matching dof addresses."""
    quat_qpos: torch.Tensor
    """[n_quat, 4] qpos addresses of each quaternion (w, x, y, z)."""
    quat_dofs: torch.Tensor
    """[n_quat, 3] matching dof addresses of its rotation vector."""

    @staticmethod
    def from_model(m: mujoco.MjModel) -> JointLayout:
        lin_q, lin_d, quat_q, quat_d = [], [], [], []
        for j in range(m.njnt):
            t, qa, da = int(m.jnt_type[j]), int(m.jnt_qposadr[j]), int(m.jnt_dofadr[j])
            if t == _FREE:
                lin_q += [qa, qa + 1, qa + 2]
                lin_d += [da, da + 1, da + 2]
                quat_q.append([qa + 3 + i for i in range(4)])
                quat_d.append([da + 3 + i for i in range(3)])
            elif t == _BALL:
                quat_q.append([qa + i for i in range(4)])
                quat_d.append([da + i for i in range(3)])
            else:
                lin_q.append(qa)
                lin_d.append(da)
        return JointLayout(
            nq=m.nq,
            nv=m.nv,
            jnt_type=np.array(m.jnt_type),
            jnt_qposadr=np.array(m.jnt_qposadr),
            jnt_dofadr=np.array(m.jnt_dofadr),
            linear_qpos=torch.tensor(lin_q, dtype=torch.long),
            linear_dofs=torch.tensor(lin_d, dtype=torch.long),
            quat_qpos=torch.tensor(quat_q, dtype=torch.long).reshape(-1, 4),
            quat_dofs=torch.tensor(quat_d, dtype=torch.long).reshape(-1, 3),
        )

    def to(self, device: str | torch.device) -> JointLayout:
        """The same layout with its index tensors on ``device``."""
        return dataclasses.replace(
            self,
            linear_qpos=self.linear_qpos.to(device),
            linear_dofs=self.linear_dofs.to(device),
            quat_qpos=self.quat_qpos.to(device),
            quat_dofs=self.quat_dofs.to(device),
        )

    def qpos_of(self, joint: int) -> np.ndarray:
        """qpos addresses of one joint."""
        start = int(self.jnt_qposadr[joint])
        return np.arange(start, start + _QPOS_WIDTH[int(self.jnt_type[joint])])

    def dofs_of(self, joint: int) -> np.ndarray:
        """dof addresses of one joint."""
        start = int(self.jnt_dofadr[joint])
        return np.arange(start, start + _DOF_WIDTH[int(self.jnt_type[joint])])


def quat_multiply(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """Hamilton product of [..., 4] quaternions (w, x, y, z)."""
    aw, ax, ay, az = a.unbind(-1)
    bw, bx, by, bz = b.unbind(-1)
    return torch.stack(
        (
            aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
        ),
        dim=-1,
    )


def quat_conjugate(q: torch.Tensor) -> torch.Tensor:
    return q * q.new_tensor([1.0, -1.0, -1.0, -1.0])


def quat_to_rotvec(q: torch.Tensor) -> torch.Tensor:
    """[..., 4] unit quaternion -> [..., 3] rotation vector of the shorter rotation."""
    q = torch.where(q[..., :1] < 0, -q, q)
    v = q[..., 1:]
    sin_half = torch.linalg.vector_norm(v, dim=-1, keepdim=True)
    angle = 2.0 * torch.atan2(sin_half, q[..., :1])
    tiny = sin_half < 1e-12
    scale = torch.where(tiny, 2.0 / q[..., :1].clamp_min(1e-12), angle / torch.where(tiny, 1.0, sin_half))
    return v * scale


def rotvec_to_quat(r: torch.Tensor) -> torch.Tensor:
    """[..., 3] rotation vector -> [..., 4] unit quaternion."""
    angle = torch.linalg.vector_norm(r, dim=-1, keepdim=True)
    half = 0.5 * angle
    tiny = angle < 1e-12
    sinc = torch.where(tiny, 0.5 - angle**2 / 48.0, torch.sin(half) / torch.where(tiny, 1.0, angle))
    return torch.cat((torch.cos(half), r * sinc), dim=-1)


def qpos_difference(layout: JointLayout, qpos_to: torch.Tensor, qpos_from: torch.Tensor) -> torch.Tensor:
    """Tangent difference qpos_to ⊖ qpos_from: [..., nq] x [..., nq] -> [..., nv]."""
    # torch.broadcast_shapes costs more than the rest of this function on small batches: equal shapes skip it
    same = qpos_to.shape == qpos_from.shape
    shape = (qpos_to.shape if same else torch.broadcast_shapes(qpos_to.shape, qpos_from.shape))[:-1]
    out = qpos_to.new_zeros((*shape, layout.nv))
    lin_q, lin_d = layout.linear_qpos.to(qpos_to.device), layout.linear_dofs.to(qpos_to.device)
    out[..., lin_d] = qpos_to[..., lin_q] - qpos_from[..., lin_q]
    if layout.quat_qpos.numel():
        qq, qd = layout.quat_qpos.to(qpos_to.device), layout.quat_dofs.to(qpos_to.device)
        q_to, q_from = qpos_to[..., qq], qpos_from[..., qq]
        out[..., qd] = quat_to_rotvec(quat_multiply(quat_conjugate(q_from), q_to))
    return out


def qpos_integrate(layout: JointLayout, qpos: torch.Tensor, dq: torch.Tensor) -> torch.Tensor:
    """qpos ⊕ dq: [..., nq] x [..., nv] -> [..., nq]; quaternions renormalised."""
    shape = torch.broadcast_shapes(qpos.shape[:-1], dq.shape[:-1])
    out = qpos.expand(*shape, layout.nq).clone()
    lin_q, lin_d = layout.linear_qpos.to(qpos.device), layout.linear_dofs.to(qpos.device)
    out[..., lin_q] = out[..., lin_q] + dq[..., lin_d]
    if layout.quat_qpos.numel():
        qq, qd = layout.quat_qpos.to(qpos.device), layout.quat_dofs.to(qpos.device)
        quat = quat_multiply(out[..., qq], rotvec_to_quat(dq[..., qd]))
        out[..., qq] = quat / torch.linalg.vector_norm(quat, dim=-1, keepdim=True)
    return out


def state_difference(
    layout: JointLayout,
    qpos_to: torch.Tensor,
    qvel_to: torch.Tensor,
    qpos_from: torch.Tensor,
    qvel_from: torch.Tensor,
) -> torch.Tensor:
    """Tangent difference of full states (qpos, qvel): -> [..., 2 nv] ordered (dq, dqvel)."""
    return torch.cat((qpos_difference(layout, qpos_to, qpos_from), qvel_to - qvel_from), dim=-1)


def normalize_quaternions(layout: JointLayout, qpos: torch.Tensor) -> torch.Tensor:
    """Return qpos [..., nq] with every quaternion scaled to unit length; one of norm below 1e-15 (a box draw
    of (0, 0, 0, 0), where the box holds it) becomes the identity (1, 0, 0, 0), as MuJoCo's ``mju_normalize4``
    makes it (it used to stay (0, 0, 0, 0), no rotation at all)."""
    if not layout.quat_qpos.numel():
        return qpos
    out = qpos.clone()
    qq = layout.quat_qpos.to(qpos.device)
    quat = out[..., qq]
    norm = torch.linalg.vector_norm(quat, dim=-1, keepdim=True)
    identity = torch.zeros_like(quat)
    identity[..., 0] = 1.0
    out[..., qq] = torch.where(norm < _MIN_QUAT_NORM, identity, quat / norm.clamp_min(_MIN_QUAT_NORM))
    return out
