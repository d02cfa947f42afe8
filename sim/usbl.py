"""The simulated base-station USBL, with its real message chain.

1. The transceiver at the base (default: at the dock) pings at ``rate_hz`` whenever it is idle.
2. The ping travels to the vehicle's modem (true sound speed, the modem's true, moving
   position); the modem replies ``turnaround_s`` after it hears the ping.  **That reply is the
   fix's time of validity**: it is where the vehicle was when the base heard it.
3. The reply travels back; the base measures the two-way travel time and the direction of
   arrival, subtracts the (known) turnaround, converts time to range with *its* sound speed
   (the ``sound_speed_error`` fault makes it wrong) and computes the fix:
   range σ = range_sigma_m + range_sigma_fraction · R, azimuth and elevation σ each
   ``bearing_sigma_deg`` — so the position error grows with slant range.  Fixes can drop out
   (``dropout_probability``, the ``usbl_dropout`` fault) or be outliers (``usbl_outlier``).
4. ``fix_time_s`` later the base sends the fix to the vehicle as an acoustic message:
   ``preamble_s + message_bits / bit_rate_bps`` long; it arrives when its end reaches the moving
   vehicle; the modem and driver add ``processing_latency_s``.

So t_arrival − t_valid = R/c (reply) + fix_time + message duration + R'/c (message) + processing:
≈ 1.0 s in a 20 m basin with the defaults, and 1 s + 2 × 0.67 s at 1 km.

Wavefront arrivals at the moving modem are found between physics steps by linear interpolation
of c (t − t_emit) − |p(t) − p_base|, so the chain is exact to far below a millisecond.

Defaults: an Evologics S2C R 18/34 USBL-class system (datasheet: slant-range accuracy ~0.01 m,
bearing resolution 0.1°; positioning accuracy stated as 0.1–0.5 % of slant range in good
conditions).  Here: 0.02 m + 0.1 % range σ, 0.5° bearing σ (a concrete basin's multipath is far
from good conditions), 2 % dropouts, 1482 m/s (fresh water at 20 °C).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

import numpy as np
from icedock.config import Ranged
from icedock.contracts import UsblSample
from icedock.sim import frames
from icedock.sim.faults import FaultSchedule, SoundSpeedError, UsblDropout, UsblOutlier
from icedock.sim.sensing import Schedule, ScheduledSensor, SensorSetup, SensorSpec, Truth

SOUND_SPEED_FRESH_20C = 1482.0  # m/s
MAX_SPEED = 5.0  # m/s, no vehicle here is faster: bounds when a wavefront can arrive


@dataclass(frozen=True)
class UsblConfig(Ranged):
    """The ``usbl`` section: ping rate, sound speed, the fix's noise and dropouts, and the
    message chain's timings."""

    rate_hz: float = field(default=1.0, metadata={"min": 0.01, "max": 10.0, "unit": "Hz"})
    sound_speed_mps: float = field(
        default=SOUND_SPEED_FRESH_20C, metadata={"min": 1300.0, "max": 1700.0, "unit": "m/s"}
    )
    modem_position_b: tuple[float, float, float] = (
        0.0,
        0.0,
        0.0,
    )  # m, the vehicle's modem, lever arm from CO
    max_range_m: float = field(default=3500.0, metadata={"min": 0.0, "unit": "m"})
    turnaround_s: float = field(default=0.02, metadata={"min": 0.0, "unit": "s"})
    # σ > 0 (the fix's reported covariance must be definite): a millimetre and 0.01° at least
    range_sigma_m: float = field(default=0.02, metadata={"min": 1e-3, "unit": "m"})
    range_sigma_fraction: float = field(default=0.001, metadata={"min": 0.0})
    bearing_sigma_deg: float = field(default=0.5, metadata={"min": 0.01, "unit": "deg"})
    dropout_probability: float = field(default=0.02, metadata={"min": 0.0, "max": 1.0})
    fix_time_s: float = field(default=0.3, metadata={"min": 0.0, "unit": "s"})
    preamble_s: float = field(default=0.25, metadata={"min": 0.0, "unit": "s"})
    message_bits: int = field(default=128, metadata={"min": 1})
    bit_rate_bps: float = field(default=1000.0, metadata={"min": 1.0, "unit": "bit/s"})
    processing_latency_s: float = field(default=0.3, metadata={"min": 0.0, "unit": "s"})

    @property
    def message_duration(self) -> float:
        """How long sending the fix takes, s: preamble plus bits over the bit rate."""
        return self.preamble_s + self.message_bits / self.bit_rate_bps


@dataclass(frozen=True)
class UsblBase:
    """The base transceiver: where it is (the acoustics), and where the base station believes
    it is (its survey, which turns a measured range and direction into a fix in n).

    ``c_t_n`` is the transceiver's frame in n; it measures azimuth about its z axis from its x
    axis and elevation towards its z.  Unsurveyed (None): the base knows the true pose.  A
    fix's covariance is the measurement's alone: the survey's error is the same on every fix (a
    bias), which white covariance cannot say; the vehicle is told the survey and its σ and
    estimates the error (contracts.UsblTransceiverPrior)."""

    position_n: np.ndarray
    c_t_n: np.ndarray = field(default_factory=lambda: np.eye(3))
    surveyed: tuple[np.ndarray, np.ndarray] | None = None  # (position in n, C_t^n)

    @classmethod
    def at(cls, position_n) -> UsblBase:
        """A transceiver aligned with n at ``position_n``, surveyed exactly."""
        return cls(np.asarray(position_n, float))

    @property
    def survey(self) -> tuple[np.ndarray, np.ndarray]:
        """The pose the base computes fixes with."""
        return self.surveyed if self.surveyed is not None else (self.position_n, self.c_t_n)


@dataclass
class _Wavefront:
    """Sound emitted at the base at ``t_emit``; ``arrive(t, p)`` runs when it reaches the modem."""

    t_emit: float
    arrive: Callable[[float, np.ndarray], None]


@dataclass
class _At:
    """Something that happens at the modem at time ``t``: ``run(t, p)``."""

    t: float
    run: Callable[[float, np.ndarray], None]


class Usbl(ScheduledSensor[UsblConfig]):
    """The base station's fixes of the vehicle, delivered through the acoustic message chain of
    the module docstring: late, and valid where the vehicle replied, not where it is."""

    NAME = "usbl"

    def __init__(
        self,
        config: UsblConfig,
        base: UsblBase,
        vehicle_body: int,
        rng: np.random.Generator,
        faults: FaultSchedule,
    ):
        super().__init__(config)
        self.base = np.asarray(base.position_n, float)
        self._c_t_n = np.asarray(base.c_t_n, float)
        self._survey = tuple(np.asarray(a, float) for a in base.survey)
        self.rng = rng
        self.faults = faults
        self._body = vehicle_body
        self._r = np.asarray(config.modem_position_b, float)
        self._c = config.sound_speed_mps
        self._events: list[_Wavefront | _At] = []
        self._busy = False
        # the previous poll's time and modem position (n), or, after a poll that skipped the
        # chain, the body's raw MuJoCo pose (xpos, xmat), converted only if an event needs it
        self._prev: tuple[float, np.ndarray | tuple[np.ndarray, np.ndarray]] | None = None
        self._next_check = np.inf
        self._out: list[UsblSample] = []

    # ------------------------------------------------------------------ the runtime side
    def modem_position(self, data) -> np.ndarray:
        """The vehicle modem's true position in n, m."""
        return self._modem(data.xpos[self._body], data.xmat[self._body])

    def _modem(self, xpos: np.ndarray, xmat: np.ndarray) -> np.ndarray:
        p = frames.mj_to_ned(xpos)
        if self._r.any():
            p = p + frames.c_b_n_from_mj(xmat.reshape(3, 3)) @ self._r
        return p

    def poll(self, sim, t: float, truth: Callable[[], Truth]) -> list[UsblSample]:
        """The suite's poll: :meth:`advance` to the simulator's time (the chain reads the
        modem's pose itself, only when an event needs it)."""
        return self.advance(sim.data)

    def advance(self, data) -> list[UsblSample]:
        """Advance the message chain to ``data.time``; returns fixes whose message has now been
        received (their t_arrival may still lie ahead, by the processing latency)."""
        t = float(data.time)
        ping = self.schedule.due(t)
        if not ping and (not self._events or t < self._next_check):
            if self._events:  # remember the body's pose (converted only if used) for interpolation
                self._prev = (t, (data.xpos[self._body].copy(), data.xmat[self._body].copy()))
            return []
        p = self.modem_position(data)
        if ping and self._busy:
            self.counters.dropped["base_busy"] += 1
        elif ping:
            self._ping(t, p)
        if self._events:
            self._advance(t, p)
        self._prev = (t, p)
        self._next_check = min((self._earliest(e, t, p) for e in self._events), default=np.inf)
        out, self._out = self._out, []
        return out

    # ------------------------------------------------------------------ the chain
    def _ping(self, t: float, p: np.ndarray) -> None:
        if np.linalg.norm(p - self.base) > self.config.max_range_m:
            self.counters.dropped["out_of_range"] += 1
            return
        self._busy = True
        self._prev = (t, p)
        self._events.append(_Wavefront(t, lambda t_rx, _p: self._heard_ping(t, t_rx)))

    def _heard_ping(self, t_ping: float, t_rx: float) -> None:
        self._events.append(
            _At(
                t_rx + self.config.turnaround_s,
                lambda t_reply, p_reply: self._reply(t_ping, t_reply, p_reply),
            )
        )

    def _reply(self, t_ping: float, t_reply: float, p_reply: np.ndarray) -> None:
        """The base hears the reply (the base is fixed, so this time is known now) and fixes it."""
        # np.float64: the runtime type of the norm, which numpy's stubs give as floating[Any]
        t_base = t_reply + np.float64(np.linalg.norm(p_reply - self.base)) / self._c
        fix = self._fix(t_base - t_ping - self.config.turnaround_s, p_reply, t_reply)
        t_send = t_base + self.config.fix_time_s
        if fix is None:
            self._events.append(_At(t_send, lambda _t, _p: self._free()))
            return
        t_end = t_send + self.config.message_duration
        self._events.append(_At(t_end, lambda _t, _p: self._free()))
        self._events.append(_Wavefront(t_end, lambda t_rx, _p: self._deliver(fix, t_reply, t_rx)))

    def _free(self) -> None:
        self._busy = False

    def _fix(
        self, two_way_time: float, p_reply: np.ndarray, t_reply: float
    ) -> tuple[np.ndarray, np.ndarray] | None:
        """The base's fix (north, east) and its 2×2 covariance, or None (dropped)."""
        cfg = self.config
        # every ping draws the same numbers, so a dropout or outlier never shifts later noise
        drop_u = self.rng.random()
        noise = self.rng.standard_normal(3)
        c_base = self._c + sum(f.mps for f in self.faults.active(SoundSpeedError, t_reply))
        rel = self._c_t_n.T @ (p_reply - self.base)  # in the transceiver's frame
        rng_true = np.linalg.norm(rel)
        az, el = np.arctan2(rel[1], rel[0]), np.arcsin(rel[2] / rng_true)
        sigma_r = cfg.range_sigma_m + cfg.range_sigma_fraction * rng_true
        sigma_b = np.deg2rad(cfg.bearing_sigma_deg)
        r = c_base * two_way_time / 2.0 + sigma_r * noise[0]
        az, el = az + sigma_b * noise[1], el + sigma_b * noise[2]
        if drop_u < cfg.dropout_probability:
            self.counters.dropped["dropout"] += 1
            return None
        if self.faults.active(UsblDropout, t_reply):
            self.counters.dropped["fault_dropout"] += 1
            return None
        ce, se, ca, sa = np.cos(el), np.sin(el), np.cos(az), np.sin(az)
        # the base turns the measurement into n with its survey of the transceiver
        p_survey, c_survey = self._survey
        position = (p_survey + c_survey @ (r * np.array([ce * ca, ce * sa, se])))[:2]
        for f in self.faults.active(UsblOutlier, t_reply):
            frng = self.faults.rng(f)
            if frng.random() < f.probability:
                heading = frng.uniform(0.0, 2.0 * np.pi)
                position = position + f.magnitude_m * np.array([np.cos(heading), np.sin(heading)])
                self.counters.outliers += 1
        # ∂(north, east)/∂(range, azimuth, elevation), through the surveyed attitude
        jac = (
            c_survey
            @ np.array(
                [
                    [ce * ca, -r * ce * sa, -r * se * ca],
                    [ce * sa, r * ce * ca, -r * se * sa],
                    [se, 0.0, r * ce],
                ]
            )
        )[:2]
        return position, jac @ np.diag([sigma_r**2, sigma_b**2, sigma_b**2]) @ jac.T

    def _deliver(self, fix: tuple[np.ndarray, np.ndarray], t_reply: float, t_rx: float) -> None:
        self.counters.samples += 1
        self._out.append(
            UsblSample(
                t_valid=t_reply,
                t_arrival=t_rx + self.config.processing_latency_s,
                position=fix[0],
                covariance=fix[1],
            )
        )

    # ------------------------------------------------------------------ time between polls
    def _advance(self, t: float, p: np.ndarray) -> None:
        """Run every event that happened in (previous poll, t], earliest first."""
        if self._prev is None:  # events are queued only by a ping, which sets _prev
            raise RuntimeError("USBL events without a previous poll")
        t0, p0 = self._prev
        if isinstance(p0, tuple):  # a skipped poll kept the raw MuJoCo pose
            p0 = self._modem(*p0)
        while True:
            timed = [(self._when(e, t0, p0, t, p), k) for k, e in enumerate(self._events)]
            due = [(when, k) for when, k in timed if when is not None]
            if not due:
                return
            when, k = min(due)
            event = self._events.pop(k)
            s = (when - t0) / (t - t0) if t > t0 else 1.0
            at = p0 + s * (p - p0)
            (event.arrive if isinstance(event, _Wavefront) else event.run)(when, at)

    def _earliest(self, e, t: float, p: np.ndarray) -> float:
        """A time before which ``e`` cannot happen, so polls until then can skip the chain: a
        wavefront cannot meet a modem closing in at ``MAX_SPEED`` before c(t_a − t_emit) =
        r − MAX_SPEED (t_a − t)."""
        if isinstance(e, _At):
            return e.t
        r = np.linalg.norm(p - self.base)
        return (r + self._c * e.t_emit + MAX_SPEED * t) / (self._c + MAX_SPEED)

    def _when(self, e, t0: float, p0: np.ndarray, t1: float, p1: np.ndarray) -> float | None:
        """When in (t0, t1] the event happens, or None."""
        if isinstance(e, _At):
            return max(e.t, t0) if e.t <= t1 + Schedule.EPS else None
        g1 = self._c * (t1 - e.t_emit) - np.linalg.norm(p1 - self.base)
        if g1 < 0.0:
            return None
        g0 = self._c * (t0 - e.t_emit) - np.linalg.norm(p0 - self.base)
        return t1 if g0 >= 0.0 or g1 == g0 else t0 + (t1 - t0) * (-g0) / (g1 - g0)


def _build(config: UsblConfig, run: SensorSetup) -> Usbl | None:
    """A USBL only where the world has a base transceiver."""
    if run.usbl_base is None:
        return None
    return Usbl(config, run.usbl_base, run.sim.hydro.body, run.rng(Usbl.NAME), run.faults)


SENSOR = SensorSpec(
    Usbl.NAME, UsblConfig, UsblSample, _build, faults=(UsblOutlier, UsblDropout, SoundSpeedError)
)
