"""Closed loop on true state: the controller reaches the fig. 7 waypoints, with model mismatch."""

import numpy as np
import pytest
from basin_loop import basin, fig7_waypoints, fly_to
from icedock.contracts import matrix_to_euler, wrap_angle
from icedock.vehicle.control import Allocator, Controller
from icedock.vehicle.guidance import LineOfSight
from icedock.vehicle.params import Mismatch, load_params


@pytest.mark.parametrize(
    "mismatch", [Mismatch(), Mismatch.uniform(0.2)], ids=["default-mismatch", "20%-model-error"]
)
def test_reaches_fig7_waypoints_precisely(mismatch):
    sim, nominal = basin(mismatch, seed=4)
    ctl, los = Controller(nominal), LineOfSight()
    for wp in fig7_waypoints():
        start = sim.truth().position
        reached, took, log = fly_to(sim, ctl, los, wp, timeout=120.0, hold=5.0)
        assert reached, f"did not reach {wp.position} within 120 s"
        pos = np.array([p for p, _ in log])
        rpy = np.array([matrix_to_euler(c) for _, c in log])
        final_pos, final_rpy = pos[-1], rpy[-1]
        # reached and held for 5 s: within 0.1 m and 2° of yaw at the end of the hold
        assert np.linalg.norm(final_pos - wp.position) < 0.1
        assert abs(np.rad2deg(wrap_angle(final_rpy[2] - wp.attitude[2]))) < 2.0
        assert (
            np.rad2deg(np.abs(rpy[:, :2])).max() < 3.0
        )  # roll and pitch stay within 3° all the way
        path = (wp.position - start) / np.linalg.norm(wp.position - start)
        overshoot = ((pos - wp.position) @ path).max()
        assert overshoot < 0.3


def test_allocation_saturates_by_priority():
    p = load_params()
    alloc = Allocator(p, Controller(p).cfg.allocation_weights)
    # a feasible wrench is reproduced exactly
    tau = np.array([20.0, -10.0, 15.0, 0.0, 3.0, -2.0])
    f, sat = alloc.allocate(tau)
    assert not sat
    np.testing.assert_allclose(p.allocation_matrix() @ f, tau * [1, 1, 1, 0, 1, 1], atol=1e-9)
    # an infeasible one: thrusts within limits, heave (weighted highest) kept, surge given up first
    tau = np.array([500.0, 0.0, 40.0, 0.0, 0.0, 0.0])
    f, sat = alloc.allocate(tau)
    assert sat and np.all(np.abs(f) <= p.max_thrusts() + 1e-9)
    achieved = p.allocation_matrix() @ f
    assert achieved[2] == pytest.approx(40.0, rel=1e-6)
    assert achieved[0] == pytest.approx(p.max_thrusts()[:2].sum(), rel=1e-6)
