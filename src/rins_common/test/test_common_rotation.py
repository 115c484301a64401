"""rins_common.rotation against independent forms (plain pytest, no ROS)."""
from __future__ import annotations

import numpy as np
from numpy.testing import assert_allclose

from rins_common.rotation import (
    dcm_to_quat,
    qrotate_s,
    qtorotvec_s,
    quat_conj,
    quat_from_rotvec,
    quat_mul,
    quat_rotate,
    quat_to_dcm,
    quat_to_rotvec,
    slerp,
)

RNG = np.random.default_rng(11)
Q = RNG.normal(size=(200, 4))
Q /= np.linalg.norm(Q, axis=1, keepdims=True)
V = RNG.normal(size=(200, 3))


def test_rotate_is_the_hamilton_sandwich():
    # q v q* with v as a pure quaternion: the definition, by quaternion products only
    pure = np.concatenate([V, np.zeros((len(V), 1))], axis=1)
    want = quat_mul(quat_mul(Q, pure), quat_conj(Q))[:, :3]
    assert_allclose(quat_rotate(Q, V), want, rtol=0, atol=1e-14)


def test_rotate_equals_the_dcm_and_the_compiled_scalar_form():
    assert_allclose(quat_rotate(Q, V), np.einsum("nij,nj->ni", quat_to_dcm(Q), V),
                    rtol=0, atol=1e-14)
    out = np.empty(3)
    for q, v, got in zip(Q[:20], V[:20], quat_rotate(Q[:20], V[:20])):
        qrotate_s(q, v[0], v[1], v[2], out)
        assert_allclose(got, out, rtol=0, atol=1e-15)


def test_rotate_broadcasts_one_quaternion_or_one_vector():
    assert_allclose(quat_rotate(Q[0], V), quat_rotate(np.tile(Q[0], (len(V), 1)), V), atol=0)
    assert_allclose(quat_rotate(Q, V[0]), quat_rotate(Q, np.tile(V[0], (len(Q), 1))), atol=0)
    assert quat_rotate(Q[0], V[0]).shape == (3,)


def test_dcm_is_orthonormal_and_round_trips():
    m = quat_to_dcm(Q)
    assert_allclose(np.einsum("nij,nkj->nik", m, m), np.broadcast_to(np.eye(3), m.shape),
                    rtol=0, atol=1e-14)
    assert_allclose(np.linalg.det(m), 1.0, rtol=0, atol=1e-14)
    q_back = dcm_to_quat(m)
    sign = np.where(Q[:, 3:] < 0, -1.0, 1.0)     # dcm_to_quat gives the scalar part >= 0
    assert_allclose(q_back, Q * sign, rtol=0, atol=1e-14)
    assert quat_to_dcm(Q[0]).shape == (3, 3)


def test_scalar_rotation_vector_equals_the_array_form():
    # every sign of the scalar part, tiny angles (the series branch) and angles near pi
    qs = np.concatenate([Q[:50], -Q[:50], quat_from_rotvec(RNG.normal(size=(20, 3)) * 1e-6),
                         quat_from_rotvec(np.array([[np.pi - 1e-9, 0.0, 0.0]]))])
    out = np.empty(3)
    for q, want in zip(qs, quat_to_rotvec(qs)):
        qtorotvec_s(q, out)
        assert_allclose(out, want, rtol=0, atol=1e-15)


def test_slerp_is_shoemakes_formula_and_a_constant_rate_turn():
    # Shoemake (1985): (sin((1 - f) W) q_a + sin(f W) q_b) / sin W, W = acos(q_a . q_b),
    # with q_b's sign taken so that the path is the shorter one
    qa, qb = Q[:100], Q[100:]
    frac = RNG.uniform(0.0, 1.0, size=100)
    sign = np.where(np.sum(qa * qb, axis=1) < 0, -1.0, 1.0)[:, None]
    w = np.arccos(np.clip(np.sum(qa * qb * sign, axis=1), -1.0, 1.0))[:, None]
    f = frac[:, None]
    want = (np.sin((1 - f) * w) * qa + np.sin(f * w) * qb * sign) / np.sin(w)
    got = slerp(qa, qb, frac)
    assert_allclose(got * np.where(np.sum(got * want, axis=1) < 0, -1.0, 1.0)[:, None], want,
                    rtol=0, atol=1e-13)
    # a turn at constant rate about a fixed axis: the attitude at fraction f of it
    axis = V[:100] / np.linalg.norm(V[:100], axis=1, keepdims=True)
    angle = RNG.uniform(0.0, 3.0, size=100)
    q_end = quat_mul(qa, quat_from_rotvec(axis * angle[:, None]))
    assert_allclose(slerp(qa, q_end, frac), quat_mul(qa, quat_from_rotvec(
        axis * (frac * angle)[:, None])), rtol=0, atol=1e-14)
    # the ends, and one quaternion broadcast against many fractions
    assert_allclose(slerp(qa, qb, np.zeros(100)), qa, rtol=0, atol=1e-15)
    assert_allclose(np.abs(np.sum(slerp(qa, qb, np.ones(100)) * qb, axis=1)), 1.0, atol=1e-14)
    assert slerp(qa[0], qb[0], np.array([0.25, 0.5, 0.75])).shape == (3, 4)
