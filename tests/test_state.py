"""Tangent-space state arithmetic against mujoco.mj_differentiatePos / mj_integratePos."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
import torch

from jacta_warp.state import JointLayout, broadcast_shape, normalize_quaternions, qpos_difference, qpos_integrate

MJCF = """
<mujoco>
  <worldbody>
    <body><freejoint/><geom size="0.1"/></body>
    <body pos="1 0 0"><joint type="ball"/><geom size="0.1"/>
      <body pos="0 0 0.3"><joint type="hinge"/><joint type="slide"/><geom size="0.1"/></body>
    </body>
  </worldbody>
</mujoco>
"""


def random_qpos(m: mujoco.MjModel, rng: np.random.Generator) -> np.ndarray:
    d = mujoco.MjData(m)
    mujoco.mj_integratePos(m, d.qpos, rng.normal(size=m.nv), 1.0)
    return d.qpos.copy()


def test_difference_and_integration_match_mujoco() -> None:
    m = mujoco.MjModel.from_xml_string(MJCF)
    layout = JointLayout.from_model(m)
    rng = np.random.default_rng(0)
    for _ in range(20):
        q1, q2 = random_qpos(m, rng), random_qpos(m, rng)
        expected = np.zeros(m.nv)
        mujoco.mj_differentiatePos(m, expected, 1.0, q1, q2)
        ours = qpos_difference(layout, torch.from_numpy(q2), torch.from_numpy(q1)).numpy()
        np.testing.assert_allclose(ours, expected, atol=1e-9)
        dq = rng.normal(size=m.nv)
        integrated = q1.copy()
        mujoco.mj_integratePos(m, integrated, dq, 1.0)
        back = qpos_integrate(layout, torch.from_numpy(q1), torch.from_numpy(dq)).numpy()
        np.testing.assert_allclose(back, integrated, atol=1e-9)


def test_difference_is_batched_and_zero_for_equal_states() -> None:
    m = mujoco.MjModel.from_xml_string(MJCF)
    layout = JointLayout.from_model(m)
    rng = np.random.default_rng(1)
    q = torch.from_numpy(np.stack([random_qpos(m, rng) for _ in range(6)])).reshape(2, 3, m.nq)
    assert qpos_difference(layout, q, q).abs().max() < 1e-7
    assert qpos_difference(layout, q, q.flip(1)).shape == (2, 3, m.nv)


def test_normalising_scales_quaternions_and_makes_a_zero_one_the_identity_as_mujoco() -> None:
    m = mujoco.MjModel.from_xml_string(MJCF)
    layout = JointLayout.from_model(m)  # free joint: qpos 3:7, ball joint: qpos 7:11
    qpos = torch.zeros(2, m.nq)
    qpos[0, 3:7] = torch.tensor([0.0, 2.0, 0.0, 0.0])
    out = normalize_quaternions(layout, qpos)  # row 1 and row 0's ball joint: (0, 0, 0, 0)
    for q, ours in ((qpos[0, 3:7], out[0, 3:7]), (qpos[0, 7:11], out[0, 7:11]), (qpos[1, 3:7], out[1, 3:7])):
        expected = q.double().numpy().copy()
        mujoco.mju_normalize4(expected)  # (0, 0, 0, 0) -> (1, 0, 0, 0)
        np.testing.assert_array_equal(ours.numpy(), expected.astype(np.float32))
    assert torch.equal(out[:, :3], qpos[:, :3]) and torch.equal(out[:, 11:], qpos[:, 11:])


def test_broadcast_shape_is_torchs() -> None:
    cases = [((3, 4), (3, 4)), ((2, 1, 5), (4, 5)), ((5,), (7, 1, 5)), ((), (2, 3)), ((1, 1), (6, 1)), ((0, 3), (1, 3))]
    for a, b in cases:
        assert broadcast_shape(torch.Size(a), torch.Size(b)) == tuple(torch.broadcast_shapes(a, b)), (a, b)
    with pytest.raises(RuntimeError, match=r"shapes \[2, 3\] and \[4, 3\] do not broadcast"):
        broadcast_shape(torch.Size([2, 3]), torch.Size([4, 3]))
