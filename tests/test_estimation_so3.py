"""Property tests of SO(3) exp/log and the INS state's ⊞/⊟ (hypothesis), scipy as the reference."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from icedock.estimation import so3
from icedock.estimation.ins import NAV_DIM, NavState, inv_retract, retract
from scipy.spatial.transform import Rotation

unit = (
    st.tuples(*[st.floats(-1.0, 1.0)] * 3)
    .map(np.array)
    .filter(lambda a: np.linalg.norm(a) > 1e-3)
    .map(lambda a: a / np.linalg.norm(a))
)
angle = st.one_of(
    st.floats(0.0, np.pi - 1e-6), st.floats(0.0, 1e-6), st.floats(np.pi - 1e-3, np.pi - 1e-9)
)
rotvec = st.builds(lambda a, t: a * t, unit, angle)


@given(rotvec)
def test_exp_matches_scipy(phi):
    assert np.allclose(so3.exp(phi), Rotation.from_rotvec(phi).as_matrix(), atol=1e-12)


@given(rotvec)
def test_log_inverts_exp_up_to_pi(phi):
    # Below π the rotation vector is unique, and the symmetric-part branch keeps it accurate
    # up to π − 1e-9 (the axial part alone would lose the axis there).
    assert np.allclose(so3.log(so3.exp(phi)), phi, atol=1e-9)


@given(unit, st.floats(np.pi - 1e-7, np.pi))
def test_exp_log_round_trip_at_pi(axis, theta):
    """At π, φ and −φ are the same rotation: compare rotations, and |log| = θ."""
    c = so3.exp(axis * theta)
    phi = so3.log(c)
    assert np.isclose(np.linalg.norm(phi), theta, atol=1e-9)
    assert np.allclose(so3.exp(phi), c, atol=1e-9)


@given(unit, st.floats(1e-14, 1e-5))
def test_log_keeps_relative_precision_near_identity(axis, theta):
    phi = axis * theta
    assert np.linalg.norm(so3.log(so3.exp(phi)) - phi) <= 1e-8 * theta


def test_batch_shapes_and_random_rotations():
    c = Rotation.random(500, random_state=1).as_matrix()
    phi = so3.log(c)
    assert phi.shape == (500, 3) and np.all(np.linalg.norm(phi, axis=1) <= np.pi + 1e-12)
    assert np.allclose(so3.exp(phi), c, atol=1e-12)
    assert np.allclose(so3.exp(phi.reshape(5, 100, 3)).reshape(500, 3, 3), c, atol=1e-12)


def _state(draw_vec, draw_rot, k: int) -> NavState:
    x = NavState.single(
        so3.exp(draw_rot()), draw_vec(), draw_vec(), draw_vec(), draw_vec(), float(draw_vec()[0])
    )
    for _ in range(k):
        x = x.append_marker(draw_vec(), so3.exp(draw_rot()))
    return x


@settings(max_examples=60)
@given(st.integers(0, 2**31), st.integers(0, 3), st.floats(0.0, np.pi - 1e-6))
def test_boxplus_boxminus_round_trips(seed, k, max_angle):
    rng = np.random.default_rng(seed)

    def vec():
        return rng.normal(size=3) * 10.0

    def rot():
        a = rng.normal(size=3)
        return a / np.linalg.norm(a) * rng.uniform(0.0, max_angle)

    x, y = _state(vec, rot, k), _state(vec, rot, k)
    # x ⊞ (y ⊟ x) = y
    z = retract(x, inv_retract(x, y))
    assert (
        np.allclose(z.c, y.c, atol=1e-9)
        and np.allclose(z.e, y.e)
        and np.allclose(z.mc, y.mc, atol=1e-9)
        and np.allclose(z.mp, y.mp)
    )
    # (x ⊞ ξ) ⊟ x = ξ for a batch of tangent vectors with rotation parts below π
    xi = rng.normal(size=(5, x.dim))
    for block in [slice(3, 6)] + [
        slice(NAV_DIM + 6 * i + 3, NAV_DIM + 6 * i + 6) for i in range(k)
    ]:
        n = np.linalg.norm(xi[:, block], axis=1, keepdims=True)
        xi[:, block] *= np.minimum(1.0, max_angle / n)
    assert np.allclose(inv_retract(x, retract(x, xi)), xi, atol=1e-8)
