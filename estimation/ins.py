"""The INS model: state on the manifold, its retractions, strapdown mechanisation, process noise.

State (one point on SO(3) × R²⁶, plus k marker poses on (R³ × SO(3))ᵏ):

    C    C_b^n, attitude (SO(3))
    p    position in n (NED), m
    v    velocity in n, m/s
    bg   gyro bias, rad/s
    ba   accelerometer bias, m/s²
    bp   atmospheric-pressure offset from the configured value, Pa
    ṗa   rate of that offset, Pa/s (weather moves the air pressure in ramps, not in steps)
    ut   the USBL fixes' offset (north, east), m, and uψ their heading error, rad: the error of
         the transceiver's survey, the same on every fix (contracts.UsblTransceiverPrior)
    dθ   the DVL head's misalignment from the alignment the vehicle is told (a rotation vector
         in b, rad), and ds its scale-factor error: what the head measures is (1 + ds)
         exp(−[dθ]×) of the velocity at the head
    cθ   the camera's misalignment from the mounting the vehicle is told (a rotation vector in
         the camera frame, rad): it sees a tag's corners turned by exp(−[cθ]×)
    w    the water current (north, east), m/s: what separates the DVL's water track (velocity
         through the water) from velocity over ground
    mp_i, mC_i   pose of marker i in n (only while markers are in the state)

Tangent (error) vector, dimension 29 + 6k, ordered so that its first 9 entries are the
(δp, δθ, δv) of :class:`icedock.contracts.PoseEstimate`:

    [δp(3), δθ(3), δv(3), δbg(3), δba(3), δbp, δṗa, δut(2), δuψ, δdθ(3), δds, δcθ(3), δw(2),
     (δmp_i(3), δmθ_i(3))...]

Retraction: vectors add; rotations are perturbed on the *left*, in the navigation frame,
C = exp(δθ) Ĉ, so δθ_z is the heading error whatever the attitude (the marker prior, the
re-anchoring from tags and the USBL-only yaw growth are all stated in n), and the isotropic gyro
and accelerometer noise map to an attitude- and velocity-independent tangent noise Q.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np
from icedock.contracts import GRAVITY
from icedock.estimation import so3
from icedock.estimation.config import ImuConfig, PressureConfig, WaterTrackConfig
from numpy.typing import ArrayLike

NAV_DIM = 29
MARKER_DIM = 6
POS, ATT, VEL, BG, BA, BP, BPR, UT, UY, DA, DS, CA, CW = (
    slice(0, 3),
    slice(3, 6),
    slice(6, 9),
    slice(9, 12),
    slice(12, 15),
    15,
    16,
    slice(17, 19),
    19,
    slice(20, 23),
    23,
    slice(24, 27),
    slice(27, 29),
)
YAW = ATT.stop - 1  # δθ_z: the heading error (a left, navigation-frame attitude error)
# Tangent indices of the vector part e = [p, v, bg, ba, bp, ṗa, ut, uψ, dθ, ds, cθ, w] (all
# but the attitude; dθ and cθ are small, so vectors).
_EUCLIDEAN = np.r_[0:3, 6:NAV_DIM]
# Where p, v, bg, ba, bp, ṗa, ut, uψ, dθ, ds, cθ, w sit inside e.
E_POS, E_VEL, E_BG, E_BA, E_BP, E_BPR, E_UT, E_UY, E_DA, E_DS, E_CA, E_CW = (
    slice(0, 3),
    slice(3, 6),
    slice(6, 9),
    slice(9, 12),
    12,
    13,
    slice(14, 16),
    16,
    slice(17, 20),
    20,
    slice(21, 24),
    slice(24, 26),
)
_G_N = np.array([0.0, 0.0, GRAVITY])
_EYE3 = np.eye(3)


@dataclass(frozen=True)
class NavState:
    """A batch of B navigation states; a single state is a batch of one."""

    c: np.ndarray  # (B, 3, 3) C_b^n
    e: np.ndarray  # (B, 26) [p, v, bg, ba, bp, ṗa, ut, uψ, dθ, ds, cθ, w]
    mp: np.ndarray  # (B, k, 3)   marker positions in n
    mc: np.ndarray  # (B, k, 3, 3) C_m^n

    @property
    def dim(self) -> int:
        """Tangent dimension, 29 + 6k: what the covariance over these states must match."""
        k: int = self.mp.shape[1]
        return NAV_DIM + MARKER_DIM * k

    @property
    def p(self) -> np.ndarray:
        """Positions (B, 3), a view into ``e``."""
        return self.e[:, E_POS]

    @property
    def v(self) -> np.ndarray:
        """Velocities in n (B, 3), a view into ``e``."""
        return self.e[:, E_VEL]

    @classmethod
    def single(
        cls,
        c: ArrayLike,
        p: ArrayLike,
        v: ArrayLike = (0.0, 0.0, 0.0),
        bg: ArrayLike = (0.0,) * 3,
        ba: ArrayLike = (0.0,) * 3,
        bp: float = 0.0,
        bp_rate: float = 0.0,
        usbl: ArrayLike = (0.0,) * 3,
        dvl: ArrayLike = (0.0,) * 4,
        camera: ArrayLike = (0.0,) * 3,
        current: ArrayLike = (0.0,) * 2,
    ) -> "NavState":
        """One state (a batch of one) without markers, from its parts (``usbl``: ut, uψ;
        ``dvl``: dθ, ds; ``camera``: cθ; ``current``: w)."""
        parts = [p, v, bg, ba, [bp, bp_rate], usbl, dvl, camera, current]
        e = np.concatenate(parts).astype(float)[None]
        return cls(np.asarray(c, dtype=float)[None], e, np.zeros((1, 0, 3)), np.zeros((1, 0, 3, 3)))

    def vehicle(self) -> "NavState":
        """The same states without markers (what the dynamics act on)."""
        return NavState(self.c, self.e, self.mp[:, :0], self.mc[:, :0])

    def with_markers(self, slots: Iterable[int]) -> "NavState":
        """The same states keeping only the markers at ``slots`` (in that order)."""
        slots = list(slots)
        return NavState(self.c, self.e, self.mp[:, slots], self.mc[:, slots])

    def append_marker(self, position: np.ndarray, c_m_n: np.ndarray) -> "NavState":
        """The same states with one more marker, at the same pose in every state of the batch."""
        mp = np.concatenate([self.mp, np.broadcast_to(position, (len(self.e), 1, 3))], axis=1)
        mc = np.concatenate([self.mc, np.broadcast_to(c_m_n, (len(self.e), 1, 3, 3))], axis=1)
        return NavState(self.c, self.e, mp, mc)

    def replace(self, **kw: np.ndarray) -> "NavState":
        """A copy with fields (``c``, ``e``, ``mp``, ``mc``) replaced: the state is frozen."""
        fields = {"c": self.c, "e": self.e, "mp": self.mp, "mc": self.mc} | kw
        return NavState(**fields)


def retract(x: NavState, xi: np.ndarray) -> NavState:
    """x ⊞ ξ for a single state x and tangent vectors ξ (B, 29 + 6k)."""
    c = so3.exp(xi[:, ATT]) @ x.c
    e = x.e + xi[:, _EUCLIDEAN]
    k = x.mp.shape[1]
    if k == 0:
        return NavState(c, e, np.empty((len(xi), 0, 3)), np.empty((len(xi), 0, 3, 3)))
    if len(xi) == 1 and not xi[:, NAV_DIM:].any():
        # a Schmidt correction leaves the markers' entries exactly 0, and x ⊞ 0 is x bit for
        # bit: skip the exponentials (every update of a Schmidt filter comes here)
        return NavState(c, e, x.mp, x.mc)
    m = xi[:, NAV_DIM:].reshape(len(xi), k, MARKER_DIM)
    return NavState(c, e, x.mp + m[..., :3], so3.exp(m[..., 3:]) @ x.mc)


def inv_retract(x: NavState, y: NavState) -> np.ndarray:
    """y ⊟ x for a single state x and a batch y: the ξ with x ⊞ ξ = y."""
    xi = np.empty((len(y.e), x.dim))
    xi[:, ATT] = so3.log(y.c @ np.swapaxes(x.c, -1, -2))
    xi[:, _EUCLIDEAN] = y.e - x.e
    k = x.mp.shape[1]
    if k:
        m = xi[:, NAV_DIM:].reshape(len(y.e), k, MARKER_DIM)
        m[..., :3] = y.mp - x.mp
        m[..., 3:] = so3.log(y.mc @ np.swapaxes(x.mc, -1, -2))
    return xi


def first(x: NavState) -> NavState:
    """The state at index 0 of a batch, as a batch of one (the UKF's sigma point at the mean)."""
    return NavState(x.c[:1], x.e[:1], x.mp[:1], x.mc[:1])


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a × b over the last axis, as [a]× b (np.cross's generality costs more than the product)."""
    out: np.ndarray = np.einsum("...ij,...j->...i", so3.hat(a), b)
    return out


def _body_increments(
    x: NavState, gyro: np.ndarray, accel: np.ndarray, dt: float | np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Bias-corrected rate ω and mid-interval specific force f + ½dt ω × f (see :func:`mechanize`).

    Broadcasts over a batch of states with one sample, or one state with a sequence of samples
    (``gyro``, ``accel`` (T, 3), ``dt`` (T, 1)).
    """
    w = gyro - x.e[:, E_BG]
    f = accel - x.e[:, E_BA]
    return w, f + 0.5 * dt * cross(w, f)


def mechanize(x: NavState, gyro: np.ndarray, accel: np.ndarray, dt: float) -> NavState:
    """Strapdown step over dt with one IMU sample held constant (batch over states).

    Attitude integrates the bias-corrected rate exactly, C⁺ = C exp(ω dt).  The specific force
    is rotated with the mid-interval attitude to first order, C (f + ½dt ω × f), which removes
    the sculling error of rotating with the start attitude while the vehicle turns.  The
    pressure offset moves at its rate.
    """
    w, f_mid = _body_increments(x, gyro, accel, dt)
    a_n = np.einsum("bij,bj->bi", x.c, f_mid) + _G_N
    e = x.e.copy()
    e[:, E_POS] += (x.e[:, E_VEL] + 0.5 * dt * a_n) * dt
    e[:, E_VEL] += a_n * dt
    e[:, E_BP] += x.e[:, E_BPR] * dt
    return NavState(x.c @ so3.exp(w * dt), e, x.mp, x.mc)


def error_jacobian(
    x: NavState, c_after: np.ndarray, gyro: np.ndarray, accel: np.ndarray, dt: float
) -> np.ndarray:
    """F = ∂ξ⁺/∂ξ of :func:`mechanize` at a single state x: how a tangent error before the step
    becomes one after it, to first order in the error (NAV_DIM × NAV_DIM).  ``c_after``: the
    step's attitude Ĉ⁺ (the mechanised mean's, (1, 3, 3)).

    With the left error C = exp(δθ) Ĉ and a_n = C f_mid + g:

    * δa_n = −[Ĉ f_mid]× δθ − Ĉ (I + ½dt [ω]×) δba + ½dt Ĉ [f]× δbg (f_mid's bias terms);
    * δp⁺ = δp + dt δv + ½dt² δa_n,  δv⁺ = δv + dt δa_n;
    * δθ⁺ = δθ − dt Ĉ⁺ J_r(ω dt) δbg, with the right Jacobian of SO(3) to first order,
      J_r(φ) ≈ I − ½[φ]× (|ω dt| is a few mrad at 100 Hz);
    * δbp⁺ = δbp + dt δṗa; the biases, the offset rate, the USBL, DVL and camera calibration
      errors and the current are constant over the step.
    """
    c = x.c[0]
    w = gyro - x.e[0, E_BG]
    f = accel - x.e[0, E_BA]
    f_mid = f + 0.5 * dt * _cross3(w, f)
    # ∂a_n/∂(δθ, δbg, δba), side by side (3 × 9)
    d_a = np.hstack(
        [-_hat3(c @ f_mid), 0.5 * dt * c @ _hat3(f), -c @ (_EYE3 + 0.5 * dt * _hat3(w))]
    )
    jac = np.eye(NAV_DIM)
    jac[POS, VEL] = dt * _EYE3
    jac[POS, _A_COLUMNS] = 0.5 * dt * dt * d_a
    jac[VEL, _A_COLUMNS] = dt * d_a
    jac[ATT, BG] = -dt * c_after[0] @ (_EYE3 - 0.5 * dt * _hat3(w))
    jac[BP, BPR] = dt
    return jac


_A_COLUMNS = np.r_[ATT, BG, BA]  # the tangent columns of error_jacobian's ∂a_n block


def _hat3(a: np.ndarray) -> np.ndarray:
    """[a]× of one vector, from its floats (so3.hat is for batches; this runs at 100 Hz)."""
    x, y, z = a
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


def _cross3(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    out: np.ndarray = _hat3(a) @ b
    return out


def dead_reckon(x: NavState, gyro: np.ndarray, accel: np.ndarray, dt: np.ndarray) -> NavState:
    """:func:`mechanize` of a single state through T samples in turn.

    ``gyro``, ``accel`` are (T, 3), ``dt`` (T,).  The biases do not change along the way, so
    the rates, the body-frame specific forces and the attitude increments exp(ω dt) of all
    samples are computed at once; only the product of the increments is sequential.  Velocity
    and position are running sums taken in the same order as step-by-step mechanisation, so
    the result is the same to the last bit.
    """
    dt = np.asarray(dt, dtype=float)[:, None]
    w, f_mid = _body_increments(x, gyro, accel, dt)
    steps = so3.exp(w * dt)
    c = np.empty((len(dt) + 1, 3, 3))  # c[k]: attitude before sample k
    c[0] = x.c[0]
    for k, step in enumerate(steps):
        c[k + 1] = c[k] @ step
    a_n = np.einsum("tij,tj->ti", c[:-1], f_mid) + _G_N
    v = np.cumsum(np.concatenate([x.v, a_n * dt]), axis=0)  # v[k]: velocity before sample k
    p = np.cumsum(np.concatenate([x.p, (v[:-1] + 0.5 * dt * a_n) * dt]), axis=0)
    e = x.e.copy()
    e[:, E_POS], e[:, E_VEL] = p[-1], v[-1]
    e[:, E_BP] += x.e[:, E_BPR] * dt.sum()
    return NavState(c[-1:], e, x.mp, x.mc)


class ProcessNoise:
    """Discrete tangent noise Q(dt) = Q₁ dt + Q₂ dt² + Q₃ dt³ for the vehicle states.

    Continuous white accelerometer noise integrated into velocity and position gives the
    exact discrete blocks σ²[dt³/3, dt²/2; dt²/2, dt]; gyro noise goes into the attitude and
    the bias random walks into their states, each σ² dt.  The pressure offset is an integrated
    random walk (its rate walks, the same exact blocks as velocity and position) plus a walk
    of its own for short fluctuations.  With isotropic noise densities and a left
    (navigation-frame) attitude error these do not depend on the attitude, so Q is three
    constant matrices.  The USBL, DVL and camera calibration errors are constants: no noise.
    The current walks: the water a DVL tracks moves with eddies and the current's own changes.
    """

    def __init__(
        self,
        imu: ImuConfig,
        pressure: PressureConfig,
        water_track: WaterTrackConfig = WaterTrackConfig(),
    ):
        self.q1, self.q2, self.q3 = (np.zeros((NAV_DIM, NAV_DIM)) for _ in range(3))
        i3 = np.eye(3)
        sa2 = imu.accel_noise_density**2
        self.q1[VEL, VEL] = sa2 * i3
        self.q1[ATT, ATT] = imu.gyro_noise_density**2 * i3
        self.q1[BG, BG] = imu.gyro_bias_walk**2 * i3
        self.q1[BA, BA] = imu.accel_bias_walk**2 * i3
        self.q2[POS, VEL] = self.q2[VEL, POS] = 0.5 * sa2 * i3
        self.q3[POS, POS] = sa2 / 3.0 * i3
        sr2 = pressure.offset_rate_walk**2
        self.q1[BP, BP] = pressure.offset_walk**2
        self.q1[BPR, BPR] = sr2
        self.q2[BP, BPR] = self.q2[BPR, BP] = 0.5 * sr2
        self.q3[BP, BP] = sr2 / 3.0
        self.q1[CW, CW] = water_track.current_walk**2 * np.eye(2)

    def __call__(self, dt: float) -> np.ndarray:
        """Q over a step of ``dt`` s: IMU intervals jitter, and syncs to a measurement are short."""
        return (self.q1 + (self.q2 + self.q3 * dt) * dt) * dt


def level_from_specific_force(accel_mean: np.ndarray) -> tuple[float, float]:
    """(roll, pitch) of a vehicle at rest from its mean specific force f = −C_n^b g.

    At rest f_b = C_n^b (0, 0, −g), so f = g·(sin θ, −sin φ cos θ, −cos φ cos θ).
    """
    fx, fy, fz = accel_mean
    return float(np.arctan2(-fy, -fz)), float(np.arctan2(fx, np.hypot(fy, fz)))
