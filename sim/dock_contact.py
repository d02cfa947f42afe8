"""The dock-contact sensor: the end-stop switch reported to the vehicle as a sample.

The switch itself is the MuJoCo touch sensor ``dock_switch`` over the end stop (``sim/dock.py``):
it sums the contact normal forces there.  The dock reads it at ``rate_hz`` and tells the vehicle
"closed" when the force exceeds the scenario's ``switch_threshold``, over a link (the dock's
modem or a cable) with a latency and a dropout rate: a message that is lost never arrives.

This goes beyond the paper, whose vehicle confirms docking by distance and stillness alone; a
mission may use it as an extra finishing condition (the ``DockContact`` checker).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import mujoco
import numpy as np
from icedock.config import Ranged
from icedock.contracts import DockContactSample
from icedock.sim.dock import SWITCH
from icedock.sim.sensing import ScheduledSensor, SensorSetup, SensorSpec, Truth


@dataclass(frozen=True)
class DockContactConfig(Ranged):
    """The ``dock_contact`` section: report rate, link latency and the fraction of reports lost."""

    rate_hz: float = field(default=10.0, metadata={"min": 0.1, "max": 500.0, "unit": "Hz"})
    latency_s: float = field(default=0.2, metadata={"min": 0.0, "unit": "s"})
    dropout: float = field(
        default=0.05, metadata={"min": 0.0, "max": 1.0}
    )  # fraction of messages lost


class DockContactSensor(ScheduledSensor[DockContactConfig]):
    """The end-stop switch as the dock reports it: closed above ``threshold_n`` N of contact
    force, late by the latency, sometimes lost."""

    NAME = "dock_contact"

    def __init__(
        self,
        config: DockContactConfig,
        model: mujoco.MjModel,
        threshold_n: float,
        rng: np.random.Generator,
    ):
        sid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SENSOR, SWITCH)
        if sid < 0:
            raise ValueError(f"the world has no touch sensor '{SWITCH}' (no dock)")
        super().__init__(config)
        self.rng = rng
        self.threshold = threshold_n
        self._adr = int(model.sensor_adr[sid])

    def measure(self, data: mujoco.MjData, truth: Truth) -> DockContactSample | None:
        """The switch state now, or None when the message is lost on the way."""
        self.counters.samples += 1
        if self.rng.random() < self.config.dropout:
            self.counters.dropped["link_dropout"] += 1
            return None
        closed = bool(data.sensordata[self._adr] > self.threshold)
        return DockContactSample(
            t_valid=truth.t, t_arrival=truth.t + self.config.latency_s, closed=closed
        )


def _build(config: DockContactConfig, run: SensorSetup) -> DockContactSensor | None:
    """A switch only where the scenario's dock has one (a closing force)."""
    if run.dock_switch_threshold is None:
        return None
    return DockContactSensor(
        config, run.sim.model, run.dock_switch_threshold, run.rng(DockContactSensor.NAME)
    )


SENSOR = SensorSpec(DockContactSensor.NAME, DockContactConfig, DockContactSample, _build)
