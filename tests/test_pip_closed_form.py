"""pI_p of a two-link planar arm (URDF) against closed-form Coriolis/centrifugal expressions."""

from __future__ import annotations

import numpy as np
import pytest

import motorcap
from motorcap.constraint.error import pseudo_index
from motorcap.control.controller import Controller
from tests.conftest import DATA

# tests/data/planar2.urdf
L1, L2 = 0.6, 0.45  # joint-to-joint and joint-to-tip lengths, m
M1, M2 = 2.0, 1.2  # kg
R1, R2 = 0.3, 0.2  # COM distances, m
I1, I2 = 0.06, 0.025  # inertia about COM, about the joint axis, kg·m²
G0 = 9.81


def closed_form(q, qd):
    """M, h, g, p, J (position rows x, z) of the arm in the x-z plane, gravity along -z."""
    q1, q2 = q
    c2, s2 = np.cos(q2), np.sin(q2)
    M11 = M1 * R1**2 + I1 + M2 * (L1**2 + R2**2 + 2 * L1 * R2 * c2) + I2
    M12 = M2 * (R2**2 + L1 * R2 * c2) + I2
    M22 = M2 * R2**2 + I2
    hh = M2 * L1 * R2 * s2
    h = np.array([-hh * (2 * qd[0] * qd[1] + qd[1] ** 2), hh * qd[0] ** 2])
    c1, c12, s1, s12 = np.cos(q1), np.cos(q1 + q2), np.sin(q1), np.sin(q1 + q2)
    g = np.array([(M1 * R1 + M2 * L1) * G0 * c1 + M2 * R2 * G0 * c12, M2 * R2 * G0 * c12])
    p = np.array([L1 * c1 + L2 * c12, 0.0, 0.5 + L1 * s1 + L2 * s12])
    J = np.array([[-L1 * s1 - L2 * s12, -L2 * s12], [0.0, 0.0], [L1 * c1 + L2 * c12, L2 * c12]])
    return np.array([[M11, M12], [M12, M22]]), h, g, p, J


@pytest.fixture(scope="module")
def planar():
    return motorcap.load_robot(DATA / "planar2.urdf")


def test_dynamics_match_closed_form(planar):
    rng = np.random.default_rng(0)
    for _ in range(50):
        q, qd = rng.uniform(-3, 3, 2), rng.uniform(-3, 3, 2)
        M, h, g, p, J = closed_form(q, qd)
        np.testing.assert_allclose(planar.mass_matrix(q), M, rtol=1e-12)
        np.testing.assert_allclose(planar.velocity_product_torques(q, qd), h, rtol=1e-11, atol=1e-13)
        np.testing.assert_allclose(planar.gravity_torques(q), g, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(planar.forward_kinematics(q).position, p, atol=1e-15)
        np.testing.assert_allclose(planar.jacobian(q)[:3], J, atol=1e-15)


@pytest.mark.parametrize("kind", ["pd-feedforward", "computed-torque"])
def test_pip_matches_closed_form(planar, kind):
    rng = np.random.default_rng(1)
    worst = 0.0
    for _ in range(200):
        q = rng.uniform(-3, 3, 2)
        if abs(np.sin(q[1])) < 0.1:  # straight arm: singular, and h ≈ 0
            continue
        qd0 = rng.uniform(-3, 3, 2)
        delta = rng.uniform(-0.05, 0.05)
        kp = rng.uniform(100, 5000, 2)
        ctrl = Controller(kind, kp, np.sqrt(kp))
        res = pseudo_index(planar, planar.with_mass_error(delta), ctrl, q, qd0)
        M, h, _, _, J = closed_form(q, qd0)
        K = np.diag(1 / kp) if kind == "pd-feedforward" else np.diag(1 / kp) @ np.linalg.inv(M)
        c = -J @ K @ (delta * h)  # the signed quadratic coefficient per axis (ρ dimensionless)
        # errors relative to the coefficient's size in the plane: an axis where c crosses 0 by
        # chance has no relative accuracy of its own
        scale = np.abs(c[[0, 2]]).max()
        for axis in (0, 2):
            worst = max(worst, abs(res.quadratic[axis] - c[axis]) / scale,
                        abs(1 / res.pIp[axis] - abs(c[axis])) / scale)
        assert res.quadratic[1] == 0.0 and res.pIp[1] == np.inf  # no motion out of the plane
    assert worst <= 1e-9, worst


def test_zero_mass_error_gives_infinite_pip(planar):
    ctrl = Controller("pd-feedforward", np.array([1000.0, 500.0]), np.array([60.0, 40.0]))
    res = pseudo_index(planar, planar.with_mass_error(0.0), ctrl, [0.3, 1.0], [1.0, -2.0])
    assert np.all(np.isinf(res.pIp)) and np.all(res.quadratic == 0)


@pytest.mark.parametrize("n", [3, 6, 7, 9])
def test_pseudo_inverse_is_numpys_pinv(n, monkeypatch):
    """The generated Jacobi kernel within 2e-14 of numpy's pinv and SVD where J is well
    conditioned; near-singular (condition number 30 to 1e12) and rank-deficient ones, numpy's
    pinv to the bit."""
    from motorcap.constraint.conditioning import KERNEL_CONDITION, pseudo_inverse

    rng = np.random.default_rng(7 + n)
    J = rng.normal(size=(4000, 3, n))
    J[:20, 2] = J[:20, 1] * 1e-17  # rank-deficient: the same singular values dropped
    J[20:400, 2] = J[20:400, 1] + 10.0 ** rng.uniform(-12, -1, (380, 1)) * rng.normal(size=(380, n))
    J[400:600] *= 10.0 ** rng.uniform(-8, 8, (200, 1, 1))  # any scale
    J[600:620, :, 1] = J[600:620, :, 0]  # two equal columns: still full row rank for n > 3
    from motorcap.constraint import conditioning

    routed: list[int] = []
    svd = conditioning._svd_pseudo_inverse
    monkeypatch.setattr(conditioning, "_svd_pseudo_inverse", lambda x: routed.append(len(x)) or svd(x))
    J_plus, s = pseudo_inverse(J)
    ref, ref_s = np.linalg.pinv(J), np.linalg.svd(J, compute_uv=False)
    cond = ref_s[:, 0] / np.where(ref_s[:, 2] > 0, ref_s[:, 2], 1e-300)
    kernel = cond < KERNEL_CONDITION * (1 - 1e-9)
    assert 0.5 < kernel.mean() < 0.95  # both paths are exercised
    scale = np.abs(ref).max(axis=(1, 2))
    assert (np.abs(J_plus - ref).max(axis=(1, 2))[kernel] <= 2e-14 * scale[kernel]).all()
    np.testing.assert_allclose(s[kernel], ref_s[kernel], rtol=2e-14 * KERNEL_CONDITION, atol=0)
    assert (np.abs(s - ref_s).max(axis=1)[kernel] <= 2e-15 * ref_s[kernel, 0]).all()
    far = cond > KERNEL_CONDITION * (1 + 1e-9)
    assert routed == [int((~kernel).sum())]  # only those went through numpy's SVD
    np.testing.assert_array_equal(J_plus[far], ref[far])
    np.testing.assert_allclose(s[far], ref_s[far], rtol=1e-13, atol=0)  # svd with and without vectors: 1 ulp
    one, one_s = pseudo_inverse(J[700])  # one matrix: the same as in the batch
    np.testing.assert_array_equal(one, J_plus[700])
    np.testing.assert_array_equal(one_s, s[700])


def test_pseudo_inverse_of_fewer_than_three_columns_and_of_zero():
    from motorcap.constraint.conditioning import pseudo_inverse

    J = np.random.default_rng(3).normal(size=(50, 3, 2))
    np.testing.assert_array_equal(pseudo_inverse(J)[0], np.linalg.pinv(J))
    zero, s = pseudo_inverse(np.zeros((2, 3, 6)))
    assert np.all(zero == 0.0) and np.all(s == 0.0)
