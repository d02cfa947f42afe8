"""SensorSuite: rates, arrival order, determinism, independent streams, pressure model, counters."""

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import dataclasses

import numpy as np
import pytest
from icedock.contracts import (
    GRAVITY,
    CameraSample,
    DockContactSample,
    DvlSample,
    ImuSample,
    PressureSample,
    TagPrior,
    UsblSample,
)
from icedock.estimation.service import AIDING
from icedock.sim import camera_rig
from icedock.sim.camera import camera_mjcf
from icedock.sim.sensing import ScheduledSensor, SensorSpec, read_truth
from icedock.sim.sensor_suite import SENSORS, SensorsConfig, SensorSuite
from icedock.sim.simulator import Simulator
from icedock.sim.usbl import UsblBase
from icedock.sim.world import open_water
from icedock.vehicle.params import load_params
from sensor_world import tank

TAGS = [
    TagPrior(tag_id=2, size=0.3, position=np.array([6.0, 0.0, 2.0]), c_m_n=camera_rig.C_M_N_WALL)
]
RATES = {
    ImuSample: 100.0,
    PressureSample: 50.0,
    DvlSample: 5.0,
    CameraSample: 10.0,
    UsblSample: 1.0,
}


def stream(seed=1, seconds=5.0, usbl=True, camera_mode="geometric", sim=None):
    sim = sim or tank()
    suite = SensorSuite(
        sim,
        camera_mode=camera_mode,
        tags=TAGS,
        usbl_base=UsblBase.at((10.0, 0.0, 2.0)) if usbl else None,
        seed=seed,
    )
    polls = []
    while sim.time < seconds:
        sim.step()
        polls.append((sim.time, suite.poll(sim)))
    suite.close()
    return suite, polls


def flat(polls, kind=None):
    return [s for _, out in polls for s in out if kind is None or isinstance(s, kind)]


def same(a, b) -> bool:
    """Field-by-field equality of two sample lists, arrays included."""
    if len(a) != len(b):
        return False
    for x, y in zip(a, b):
        for f in dataclasses.fields(x):
            u, v = getattr(x, f.name), getattr(y, f.name)
            if f.name == "tags":
                if len(u) != len(v) or any(
                    p.tag_id != q.tag_id or not np.array_equal(p.pixels, q.pixels)
                    for p, q in zip(u, v)
                ):
                    return False
            elif not np.array_equal(u, v, equal_nan=True):
                return False
    return True


@pytest.fixture(scope="module")
def run():
    return stream()


def test_each_sensor_fires_at_its_rate_and_samples_arrive_in_order(run):
    suite, polls = run
    last = -np.inf
    for t, out in polls:
        for s in out:
            assert s.t_valid <= s.t_arrival <= t + 1e-9
            assert s.t_arrival >= last
            last = s.t_arrival
    for kind, rate in RATES.items():
        valid = np.array([s.t_valid for s in flat(polls, kind)])
        assert len(valid) >= 3
        if kind is not UsblSample:  # the USBL's validity is the reply, after the ping's travel
            np.testing.assert_allclose(np.diff(valid), 1.0 / rate, atol=1e-9)
    counts = suite.counters()
    assert counts["imu"]["samples"] == len(flat(polls, ImuSample))


def test_same_seed_same_streams_other_seed_other_noise(run):
    _, polls = run
    _, again = stream()
    assert same(flat(polls), flat(again))
    _, other = stream(seed=2)
    for kind in RATES:
        if (
            kind is not CameraSample
        ):  # the geometric camera's noise too, checked through its pixels below
            assert not same(flat(polls, kind), flat(other, kind))
    assert not same(flat(polls, CameraSample), flat(other, CameraSample))


def test_adding_a_sensor_leaves_the_others_noise_alone(run):
    _, polls = run
    _, without = stream(usbl=False, camera_mode="off")
    for kind in (ImuSample, PressureSample, DvlSample):
        assert same(flat(polls, kind), flat(without, kind))
    assert not flat(without, UsblSample) and not flat(without, CameraSample)


def test_pressure_is_atmosphere_plus_water_column():
    sim = tank(position_ned=(0.0, 0.0, 3.0))
    suite = SensorSuite(
        sim, camera_mode="off", seed=4, water_density=998.2, atmospheric_pressure=100_000.0
    )
    residuals = []
    while sim.time < 20.0:
        sim.step()
        for s in suite.poll(sim):
            if isinstance(s, PressureSample):
                residuals.append(
                    s.pressure - (100_000.0 + 998.2 * GRAVITY * read_truth(sim).position[2])
                )
    residuals = np.array(residuals)
    n = len(residuals)
    assert abs(n - 1000) <= 1  # 50 Hz for 20 s
    assert residuals.std() == pytest.approx(20.0, rel=4 / np.sqrt(2 * n))
    assert abs(residuals.mean()) < 4 * 20.0 / np.sqrt(n)


def test_rendered_mode_samples_the_vehicles_camera():
    params = load_params()
    xml = open_water(params, (0.0, 0.0, 2.0)).replace(
        '<freejoint name="auv"/>', '<freejoint name="auv"/>' + camera_mjcf("front")
    )
    suite, polls = stream(
        camera_mode="render", seconds=0.56, usbl=False, sim=Simulator(xml, params)
    )
    frames = flat(polls, CameraSample)
    assert len(frames) == 5 and all(f.tags == () for f in frames)  # open water: nothing to see
    assert frames[0].t_arrival - frames[0].t_valid == pytest.approx(0.05)
    with pytest.raises(ValueError, match="needs the tags"):
        SensorSuite(tank(), camera_mode="geometric")


@dataclasses.dataclass(frozen=True)
class _EchoConfig:
    rate_hz: float = 4.0
    latency_s: float = 0.1


class _DepthEcho(ScheduledSensor[_EchoConfig]):
    """A sensor written the way docs/sensors.md says: a config, a ScheduledSensor, a spec."""

    NAME = "depth_echo"

    def measure(self, data, truth):
        self.counters.samples += 1
        p = 101325.0 + 1000.0 * GRAVITY * truth.position[2]
        return PressureSample(
            t_valid=truth.t, t_arrival=truth.t + self.config.latency_s, pressure=p
        )


def test_a_sensor_is_its_spec_the_suite_needs_nothing_else():
    echo = SensorSpec("depth_echo", _EchoConfig, PressureSample, lambda c, run: _DepthEcho(c))
    sim = tank(position_ned=(0.0, 0.0, 3.0))
    suite = SensorSuite(sim, camera_mode="off", seed=3, specs=SENSORS + (echo,))
    made = {}  # id → (sample, true depth when it was made)
    suite.listeners.append(
        lambda name, s: name == "depth_echo" and made.update({id(s): (s, sim.truth().position[2])})
    )
    arrived = []
    while sim.time < 2.0:
        sim.step()
        arrived += [s for s in suite.poll(sim) if id(s) in made]
    # 4 Hz for 2 s, the last one still on its way (0.1 s latency), each as its model made it
    assert suite.counters()["depth_echo"]["samples"] == len(made) == 8
    assert len(arrived) == 7
    for s in arrived:
        assert s.t_arrival == pytest.approx(s.t_valid + 0.1)
        assert s.pressure == pytest.approx(101325.0 + 1000.0 * GRAVITY * made[id(s)][1])
    plain = SensorSuite(tank(), camera_mode="off", seed=3)
    assert plain.sensors.keys() == suite.sensors.keys() - {"depth_echo"}
    # a second "imu" replaced the real one, its counters and samples unseen (an audit)
    impostor = dataclasses.replace(echo, name="imu")
    with pytest.raises(ValueError, match="sensor 'imu' declared twice"):
        SensorSuite(tank(), camera_mode="off", seed=3, specs=SENSORS + (impostor,))


def test_the_declared_sensors_have_unique_names_sections_and_a_reader():
    names = [spec.name for spec in SENSORS]
    assert len(set(names)) == len(names)
    assert [f.name for f in dataclasses.fields(SensorsConfig)] == names
    suite = SensorSuite(
        tank(), camera_mode="geometric", tags=TAGS, usbl_base=UsblBase.at((10.0, 0.0, 2.0))
    )
    # every one built when the world has what it needs (the tank has no dock, so no switch)
    assert list(suite.sensors) == [n for n in names if n != "dock_contact"]
    assert all(sensor.NAME == name for name, sensor in suite.sensors.items())
    # every sample type reaches the vehicle's software: the IMU is the prediction, the aiding
    # sensors the estimator's table, the dock contact the leaves' feed (VehicleSoftware.routes)
    assert {spec.sample for spec in SENSORS} <= {ImuSample, *AIDING, DockContactSample}
