"""The basin world: scenario files, tag calibration draws, and what the camera sees of the dock."""

import numpy as np
import pytest
from basin_loop import DOCK, NOSE, SCENARIO, basin
from icedock.config import InputError
from icedock.contracts import euler_to_matrix
from icedock.sim.camera import RenderedCamera
from icedock.sim.faults import DOCK_ARM_PREFIX
from icedock.sim.scenario import load_scenario, realise
from icedock.sim.world import CAMERA
from scipy import stats
from scipy.spatial.transform import Rotation


def test_basin_dimensions_and_dock_as_documented():
    sim, _ = basin()
    m = sim.model
    floor = m.geom("basin_floor")
    # floor top at 8 m depth, walls 20 m apart
    assert floor.pos[2] + floor.size[2] == pytest.approx(-SCENARIO.basin.depth)
    assert m.geom("basin_wall_north").pos[0] - m.geom("basin_wall_south").pos[0] == pytest.approx(
        20.0 + 0.3
    )
    # the prefix the snag fault and the arm-contact monitor find the arms by
    arms = [m.geom(i).name for i in range(m.ngeom) if m.geom(i).name.startswith(DOCK_ARM_PREFIX)]
    assert len([a for a in arms if "mouth" not in a]) == 16 and len(arms) == 32
    assert DOCK.entrance_diameter <= 3.5 * 0.28


def test_six_ring_tags_decode_at_6_m_on_the_axis():
    c = euler_to_matrix(0.0, 0.0, DOCK.docked_heading)
    mouth_x = DOCK.tube_length + DOCK.funnel_length
    sim, _ = basin(start=DOCK.to_nav([mouth_x + 6.0 + NOSE, 0.0, 0.0]), c_b_n=c)
    cam = RenderedCamera(sim.model, CAMERA)
    ids = sorted(o.tag_id for o in cam.detect(cam.render(sim.data)))
    assert set(ids) >= {1, 2, 3, 4, 5, 6}
    assert len(ids) == len(set(ids))  # each decoded once, no phantom ids
    assert set(ids) <= {t.id for t in SCENARIO.tags}


def test_calibration_draws_have_the_stated_sigma():
    """Across seeds, calibrated − true tag poses are N(0, σ): a χ² test on the draws."""
    true = {t.tag_id: t for t in SCENARIO.true_tags()}
    dp, dth = [], []
    for seed in range(40):
        for cal in realise(SCENARIO, np.random.default_rng(seed)).calibrated_tags:
            dp.append(cal.position - true[cal.tag_id].position)
            dth.append(Rotation.from_matrix(true[cal.tag_id].c_m_n.T @ cal.c_m_n).as_rotvec())
    sp, sa = SCENARIO.calibration.sigma_position_m, np.deg2rad(SCENARIO.calibration.sigma_angle_deg)
    for err, sigma in ((np.array(dp), sp), (np.array(dth), sa)):
        chi2 = float(np.sum((err / sigma) ** 2))
        dof = err.size
        lo, hi = stats.chi2.ppf([0.0005, 0.9995], dof)
        assert lo < chi2 < hi
    assert (
        realise(SCENARIO, np.random.default_rng(3)).start_position.tolist()
        == realise(SCENARIO, np.random.default_rng(3)).start_position.tolist()
    )


def test_bad_scenario_file_names_file_and_line(tmp_path):
    bad = tmp_path / "s.yaml"
    bad.write_text("name: x\ndock:\n  yaw_deg: south\n  entrance_diameter: 0.9\nbasn: {}\n")
    with pytest.raises(InputError) as exc:
        load_scenario(str(bad))
    msg = str(exc.value)
    assert f"{bad}:3:" in msg and "yaw_deg" in msg
    assert f"{bad}:5:" in msg and "did you mean 'basin'" in msg
    with pytest.raises(
        InputError, match=r"basn: no such scenario.*did you mean 'basin'.*packaged: basin"
    ):
        load_scenario("basn")
