"""The MuJoCo body obeys the Fossen model: independent RK4 integration, hover, roll recovery."""

import numpy as np
import pytest
from icedock.contracts import euler_to_matrix, matrix_to_euler
from icedock.sim.simulator import Simulator
from icedock.sim.world import open_water
from icedock.vehicle import model
from icedock.vehicle.model import FossenModel, VehicleState
from icedock.vehicle.params import Mismatch, draw_truth, load_params
from scipy.optimize import brentq
from scipy.signal import find_peaks
from scipy.spatial.transform import Rotation

FRESH = 1000.0
REF_DT = 0.01  # s: RK4 step of the reference (5 physics steps, commands held between)

# normalised thruster commands, order: surge_port, surge_starboard, sway_fore, sway_aft,
# heave_fore, heave_aft
PROFILES = {
    "surge": [0.6, 0.6, 0, 0, 0, 0],
    "sway": [0, 0, 0.5, 0.5, 0, 0],
    "heave": [0, 0, 0, 0, 0.5, 0.5],
    "yaw": [0.15, -0.15, 0.25, -0.25, 0, 0],
}
CURRENT = (0.15, -0.1, 0.0)  # m/s NED: a brisk basin current


@pytest.fixture(scope="module")
def level_truth():
    """A truth set trimmed level (no CG error), so hover and roll have closed-form predictions."""
    return draw_truth(load_params(), Mismatch(cg_m=0.0), np.random.default_rng(3), FRESH)


@pytest.fixture(scope="module")
def truth():
    # compare on a truth set (not the nominal): the test covers what the simulator integrates
    return draw_truth(load_params(), Mismatch(), np.random.default_rng(3), FRESH)


def fly_both(params, command, heading_deg, current, duration=30.0, step_at=1.0):
    c0 = euler_to_matrix(0.0, 0.0, np.deg2rad(heading_deg))
    start = np.array([0.0, 0.0, 4.0])
    sim = Simulator(open_water(params, start, c0), params, FRESH, current)
    ref = FossenModel(params, FRESH, current)
    state = VehicleState(start, c0, np.zeros(6), np.zeros(len(command)))
    substeps = round(REF_DT / sim.dt)
    for k in range(round(duration / REF_DT)):
        u = np.asarray(command, float) if k * REF_DT >= step_at else np.zeros(len(command))
        sim.command(u)
        sim.step(substeps)
        state = ref.step(state, u, REF_DT)
    return sim.truth(), state, start


def rotation_angle_deg(a, b):
    return np.rad2deg(np.linalg.norm(Rotation.from_matrix(a.T @ b).as_rotvec()))


@pytest.mark.parametrize("heading", [0, 45, 90])
@pytest.mark.parametrize("profile", sorted(PROFILES))
@pytest.mark.parametrize(
    "current",
    [CURRENT, pytest.param((0.0, 0.0, 0.0), marks=pytest.mark.slow)],
    ids=["current", "still"],
)
def test_mujoco_body_matches_rk4_fossen_model(truth, profile, heading, current):
    mj, rk, start = fly_both(truth, PROFILES[profile], heading, current)
    travelled = np.linalg.norm(rk.position - start)
    assert travelled > 1.0  # the profile really moved the vehicle
    tol = max(0.02 * travelled, 0.02)
    assert np.linalg.norm(mj.position - rk.position) < tol, (mj.position, rk.position)
    assert rotation_angle_deg(mj.c_b_n, rk.c_b_n) < 1.0


def test_added_mass_is_body_frame_at_any_heading(truth):
    """Surge has ~5 % added mass, sway ~90 %: a yawed vehicle must still accelerate faster along
    its nose."""
    m = model.mass_matrix(truth)
    for heading in (0.0, 45.0, 90.0):
        c = euler_to_matrix(0.0, 0.0, np.deg2rad(heading))
        sim = Simulator(open_water(truth, (0, 0, 5), c), truth, FRESH)
        sim.command(np.array([1.0, 1.0, 1.0, 1.0, 0, 0]))  # equal surge and sway thrust
        sim.step(round(1.5 / sim.dt))  # past the thruster lag, still at low speed
        nu = sim.truth().nu
        # ratio of gained speeds ~ ratio of effective masses (damping still small at these speeds)
        assert nu[0] / nu[1] == pytest.approx(m[1, 1] / m[0, 0], rel=0.25)


def test_hover_rises_at_terminal_speed_and_floats(level_truth):
    truth = level_truth
    net = truth.buoyancy(FRESH) - truth.weight()
    zw, zww = truth.linear_damping[2], truth.quadratic_damping[2]
    w_terminal = (-zw + np.sqrt(zw**2 + 4 * zww * net)) / (2 * zww)
    sim = Simulator(open_water(truth, (0, 0, 6.0), np.eye(3)), truth, FRESH)
    sim.step(round(20.0 / sim.dt))
    z0 = sim.truth().position[2]
    sim.step(round(10.0 / sim.dt))
    z1 = sim.truth().position[2]
    assert (z0 - z1) / 10.0 == pytest.approx(w_terminal, rel=0.02)
    sim.step(round(150.0 / sim.dt))  # reach the surface and settle
    st = sim.truth()
    assert abs(st.nu[2]) < 1e-3

    # floats where buoyancy of the submerged part equals the weight: the hull breaks the surface
    def net_force(z):
        return (
            model.buoyancy_wrench(truth, np.array([0, 0, z]), np.eye(3), FRESH)[2] * -1
            - truth.weight()
        )

    z_eq = brentq(net_force, -truth.diameter / 2, truth.diameter / 2)
    assert st.position[2] == pytest.approx(z_eq, abs=2e-3)
    assert -truth.diameter / 2 < st.position[2] < truth.diameter / 2
    assert abs(np.rad2deg(matrix_to_euler(st.c_b_n)[:2])).max() < 0.5


def roll_mode(truth):
    """Damped natural frequency and damping ratio of the linear sway-roll system about CO."""
    m, zg, w = truth.mass, truth.cg[2], truth.weight()
    mass = np.array(
        [
            [m + truth.added_mass[1], -m * zg],
            [-m * zg, model.inertia_about_co(truth)[0, 0] + truth.added_mass[3]],
        ]
    )
    stiffness = np.array([[0.0, 0.0], [0.0, w * zg]])  # roll restoring W·BG·φ (CB at CO)
    damp = np.diag([truth.linear_damping[1], truth.linear_damping[3]])
    a = np.block(
        [
            [np.zeros((2, 2)), np.eye(2)],
            [-np.linalg.solve(mass, stiffness), -np.linalg.solve(mass, damp)],
        ]
    )
    lam = max(np.linalg.eigvals(a), key=lambda x: abs(x.imag))
    return abs(lam.imag), -lam.real / abs(lam), mass, stiffness


def test_roll_returns_upright_with_metacentric_period_and_damping(level_truth):
    truth = level_truth
    wd, zeta, mass, stiffness = roll_mode(truth)
    sim = Simulator(
        open_water(truth, (0, 0, 6.0), euler_to_matrix(np.deg2rad(20), 0, 0)), truth, FRESH
    )
    t, roll = [], []
    for _ in range(round(15.0 / 0.01)):
        sim.step(5)
        t.append(sim.time)
        roll.append(matrix_to_euler(sim.truth().c_b_n)[0])
    t, roll = np.array(t), np.array(roll)
    peaks, _ = find_peaks(roll)
    troughs, _ = find_peaks(-roll)
    period = np.mean(np.diff(t[peaks][:4]))
    assert period == pytest.approx(2 * np.pi / wd, rel=0.02)
    # per half-cycle decrement against the linear ζ plus the quadratic term's equivalent
    # linear damping 8/(3π)·K_pp·ω·A at that half-cycle's amplitude
    ext = np.sort(np.concatenate([peaks, troughs]))
    amps = np.abs(roll[ext])
    omega_n = np.sqrt(stiffness[1, 1] / (mass[1, 1] - mass[0, 1] ** 2 / mass[0, 0]))
    m_eff = stiffness[1, 1] / omega_n**2
    for a0, a1 in zip(amps[:5], amps[1:6]):
        amp = np.sqrt(a0 * a1)
        zeta_eq = zeta + 8 / (3 * np.pi) * truth.quadratic_damping[3] * omega_n * amp / (
            2 * m_eff * omega_n
        )
        predicted = np.exp(-np.pi * zeta_eq / np.sqrt(1 - zeta_eq**2))
        assert a1 / a0 == pytest.approx(predicted, rel=0.05)
    assert abs(roll[-1]) < np.deg2rad(0.5)
