"""The parameter file agrees with the formulas it cites; truth draws are seeded and bounded."""

import dataclasses
from importlib import resources

import numpy as np
import pytest
from icedock.config import InputError
from icedock.vehicle import model
from icedock.vehicle.control import ControlConfig
from icedock.vehicle.guidance import GuidanceConfig
from icedock.vehicle.params import Mismatch, draw_truth, load_params, spheroid_added_mass

FRESH = 1000.0


@pytest.fixture(scope="module")
def p():
    return load_params()


def test_geometry_and_inertia_follow_their_formulas(p):
    r = p.diameter / 2
    assert p.volume == pytest.approx(
        np.pi * r**2 * (p.length - 2 * r) + 4 / 3 * np.pi * r**3, rel=1e-4
    )
    assert p.inertia[0] == pytest.approx(p.mass * r**2 / 2, rel=1e-4)
    assert p.inertia[1] == pytest.approx(p.mass * (3 * r**2 + p.length**2) / 12, rel=1e-4)
    np.testing.assert_allclose(
        p.added_mass, spheroid_added_mass(p.length, p.volume, FRESH), rtol=1e-4
    )


def test_vehicle_is_slightly_buoyant_and_stable(p):
    net = p.buoyancy(FRESH) - p.weight()
    assert 0 < net < 0.01 * p.weight()  # slightly positive, below 1 %
    assert p.cg[2] > 0  # CG below CB (FRD z down): passive roll/pitch stability


def test_spheroid_added_mass_limits():
    # a sphere (a = b): k1 = k2 = 1/2, no rotational added mass
    r = 0.5
    a = spheroid_added_mass(2 * r * (1 + 1e-6), 4 / 3 * np.pi * r**3, FRESH)
    m_disp = FRESH * 4 / 3 * np.pi * r**3
    np.testing.assert_allclose(a[:3], 0.5 * m_disp, rtol=1e-3)
    assert abs(a[4]) < 1e-3 * m_disp * r**2


def test_thrusters_span_surge_sway_heave_yaw_pitch(p):
    b = p.allocation_matrix()
    assert b.shape == (6, 6)
    assert np.linalg.matrix_rank(b[[0, 1, 2, 4, 5]]) == 5  # all but roll (passively stable)
    np.testing.assert_allclose(b[3], 0.0, atol=1e-12)


def test_truth_draw_is_seeded_bounded_and_keeps_trim(p):
    mm = Mismatch()
    a = draw_truth(p, mm, np.random.default_rng(7), FRESH)
    b = draw_truth(p, mm, np.random.default_rng(7), FRESH)
    c = draw_truth(p, mm, np.random.default_rng(8), FRESH)
    assert a == b and a != c
    assert abs(a.mass / p.mass - 1) <= mm.mass
    np.testing.assert_array_less(
        np.abs(np.array(a.quadratic_damping) / p.quadratic_damping - 1), mm.damping + 1e-12
    )
    net_a, net_p = a.buoyancy(FRESH) - a.weight(), p.buoyancy(FRESH) - p.weight()
    assert abs(net_a - net_p) <= mm.net_buoyancy_n + 1e-9
    assert draw_truth(p, Mismatch.none(), np.random.default_rng(1), FRESH) == dataclasses.replace(
        p, name=p.name + " (truth)"
    )


def test_bad_parameter_file_names_file_line_and_field(tmp_path, p):
    src = (resources.files("icedock.vehicle") / "data" / "auv.yaml").read_text()
    bad = tmp_path / "auv.yaml"
    bad.write_text(
        src.replace("mass: 104.5", "mass: heavy").replace("diameter: 0.28", "diamter: 0.28")
    )
    with pytest.raises(InputError) as exc:
        load_params(bad)
    text = str(exc.value)
    line_of = {
        k: i + 1
        for i, line in enumerate(bad.read_text().splitlines())
        for k in ("mass:", "diamter:")
        if line.startswith(k)
    }
    assert f"{bad}:{line_of['mass:']}:" in text and "expected a number" in text
    assert f"{bad}:{line_of['diamter:']}:" in text and "did you mean 'diameter'" in text


def test_max_acceleration_bounds_the_model_from_rest(p):
    # full surge thrust from rest: the model's acceleration must not exceed the bound
    nu_dot = np.linalg.solve(
        model.mass_matrix(p), p.allocation_matrix() @ p.max_thrusts() * [1, 1, 0, 0, 0, 0]
    )
    bound = model.max_acceleration(p, FRESH)
    assert 0 < nu_dot[0] <= bound[0]
    assert bound[0] == pytest.approx(2 * 40.0 / (p.mass + p.added_mass[0]), rel=0.05)
    assert bound[1] < bound[0]  # sway has ~2x the inertia of surge


@pytest.mark.parametrize(
    ("make", "message"),
    [
        # an audit: damping mismatch 1.5 drew negative damping and added mass
        (lambda: Mismatch(damping=1.5), "Mismatch.damping: value 1.5 out of range [0.0, 0.5]"),
        (lambda: Mismatch(mass=float("nan")), "Mismatch.mass: value nan out of range"),
        # a ZeroDivisionError, and a carrot that never moved
        (lambda: ControlConfig(rate_hz=0.0), "ControlConfig.rate_hz: value 0.0 Hz out of range"),
        (lambda: GuidanceConfig(acceleration=0.0), "GuidanceConfig.acceleration: value 0.0"),
    ],
)
def test_a_configuration_made_in_python_keeps_its_ranges(make, message):
    """The ranges a YAML file is checked against (with its line) hold for an object made in
    Python too: the first value out of range is a ValueError naming its field."""
    with pytest.raises(ValueError) as err:
        make()
    assert str(err.value).startswith(message)
