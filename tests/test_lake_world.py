"""The under-ice lake (sim/scenarios/lake_under_ice.yaml, sim/lake.py): the heightfield is the
documented bottom, the DVL keeps lock over it and loses it over the trough, the ice is a
ceiling with a hole, and the dock hangs under it."""

import dataclasses

import mujoco
import numpy as np
import pytest
from icedock.contracts import euler_to_matrix
from icedock.sim import frames
from icedock.sim.dvl import Dvl, DvlConfig
from icedock.sim.faults import FaultSchedule
from icedock.sim.lake import bottom_depth, grid, ice_draft
from icedock.sim.scenario import load_scenario, realise
from icedock.sim.sensing import read_truth
from icedock.sim.simulator import Simulator
from icedock.sim.world import basin_world
from icedock.vehicle.params import load_params

SCENARIO = load_scenario("lake_under_ice")
LAKE = SCENARIO.lake


def lake_sim(position, yaw=0.0):
    world = realise(SCENARIO, np.random.default_rng(0))
    world = dataclasses.replace(
        world,
        start_position=np.asarray(position, float),
        start_c_b_n=euler_to_matrix(0.0, 0.0, yaw),
    )
    params = load_params()
    return Simulator(basin_world(world, params), params)


def ray(sim, origin_ned, direction_ned):
    geom = np.zeros(1, np.int32)
    d = mujoco.mj_ray(
        sim.model,
        sim.data,
        frames.ned_to_mj(origin_ned),
        frames.ned_to_mj(direction_ned),
        None,
        1,
        sim.hydro.body,
        geom,
    )
    name = mujoco.mj_id2name(sim.model, mujoco.mjtObj.mjOBJ_GEOM, int(geom[0])) if d >= 0 else None
    return d, name


def test_the_bottom_is_the_documented_depth_and_the_lake_as_described():
    north, east = grid(LAKE)
    depth = bottom_depth(LAKE, north[:, None], east[None, :])
    # 10-30 m over nine tenths of it (the rest: the trough), the trough beyond the DVL's range
    assert np.mean((depth >= 10.0) & (depth <= 30.0)) > 0.9
    assert depth.max() > DvlConfig().max_altitude_m + 10.0
    sim = lake_sim([0.0, 0.0, 10.0])
    rng = np.random.default_rng(3)
    for i, j in zip(rng.integers(1, len(north) - 1, 30), rng.integers(1, len(east) - 1, 30)):
        # at a sample the heightfield is the depth; between, it is triangles over the cell, so
        # within the cell's four samples
        d, name = ray(sim, [north[i], east[j], 4.0], [0.0, 0.0, 1.0])
        assert name == "lake_bottom" and 4.0 + d == pytest.approx(depth[i, j], abs=1e-3)
        n, e = north[i] + 0.37 * LAKE.cell_m, east[j] + 0.61 * LAKE.cell_m
        d, _ = ray(sim, [n, e, 4.0], [0.0, 0.0, 1.0])
        cell = depth[i : i + 2, j : j + 2]
        assert cell.min() - 1e-3 <= 4.0 + d <= cell.max() + 1e-3


def test_the_ice_is_a_ceiling_at_its_draft_except_over_the_hole():
    sim = lake_sim([50.0, 50.0, 10.0])
    d, name = ray(sim, [50.0, -50.0, 4.0], [0.0, 0.0, -1.0])
    assert name.startswith("ice_") and 4.0 - d == pytest.approx(ice_draft(LAKE), abs=1e-9)
    assert ice_draft(LAKE) == pytest.approx(0.9 * LAKE.ice_thickness_m)
    d, name = ray(sim, [*LAKE.hole_centre, 4.0], [0.0, 0.0, -1.0])
    assert name is None  # open water above the hole
    # the dock hangs from the ice: its hanger reaches the ice's underside
    hanger = sim.model.geom("dock_hanger")
    top = frames.mj_to_ned(hanger.pos)[2] - hanger.size[1]
    assert top == pytest.approx(ice_draft(LAKE), abs=1e-6)


@pytest.mark.parametrize(
    "north, east, lock",
    [
        (40.0, -100.0, True),
        (200.0, -20.0, True),
        (LAKE.trough.centre[0], LAKE.trough.centre[1], False),
    ],
)
def test_the_dvl_tracks_the_bottom_except_over_the_trough(north, east, lock):
    """Bottom track everywhere but over the trough; water track everywhere, the trough too (the
    bottom is at least 8 m deep, the tracked layer 3 m below the head)."""
    sim = lake_sim([north, east, 4.0])
    dvl = Dvl(DvlConfig(), sim.model, sim.hydro.body, np.random.default_rng(0), FaultSchedule())
    truth = read_truth(sim)
    sample = dvl.measure(sim.data, truth)
    assert sample.bottom_lock is lock
    assert dvl.water_track(truth, sim.hydro.current_ned) is not None
    if lock:  # the mean of the four beams' slant ranges × cos 25°: the bottom at their footprints
        z = 4.0 + DvlConfig().position_b[2]
        beams = DvlConfig().beams_b
        footprints = [
            (north, east) + (float(bottom_depth(LAKE, north, east)) - z) * b[:2] / b[2]
            for b in beams
        ]
        below = np.mean([float(bottom_depth(LAKE, n, e)) for n, e in footprints]) - z
        # the footprints move with the bottom's own slope (< 0.15 over these points): 2 %
        assert sample.altitude == pytest.approx(below, rel=0.02)


def test_a_lake_recording_draws_the_bottom_and_the_transceiver_where_they_are(tmp_path):
    from cli_runner import icedock
    from icedock.app.recording import read_chunks

    res = icedock(
        "run", "under_ice_survey", "--seed", 1, "--max-sim-time", 1.0,
        "--record", tmp_path / "r.rrd",
    )  # fmt: skip
    assert res.returncode == 1, res.stderr  # timed out on purpose
    chunks = read_chunks(tmp_path / "r.rrd")
    mesh = chunks["/world/lake_bottom"]
    positions = np.concatenate(
        [np.asarray(v) for b in mesh for v in b.column("Mesh3D:vertex_positions").to_pylist() if v]
    ).reshape(-1, 3)
    north, east = grid(LAKE)
    assert len(positions) == len(north) * len(east)
    # the mesh is the bottom the physics has (MuJoCo stores the samples in single precision)
    np.testing.assert_allclose(
        positions[:, 2], bottom_depth(LAKE, positions[:, 0], positions[:, 1]), atol=1e-3
    )
    assert sum(b.num_rows for b in chunks["/world/ice/boxes"]) > 0  # the ice, as wireframes
    # the post the dock hangs from, fixed to MuJoCo's world body, is drawn with the dock
    assert "/world/dock/capsules" in chunks and not any(
        e.startswith("/world/world") for e in chunks
    )
    usbl = chunks["/world/usbl_transceiver"]
    point = [v for b in usbl for v in b.column("Points3D:positions").to_pylist() if v][0]
    np.testing.assert_allclose(point[0], SCENARIO.usbl.position, atol=1e-6)


def test_a_flat_lake_bottom_is_at_its_depth():
    # no relief and no trough: MuJoCo's heightfield needs an elevation range (it refused 0)
    trough = dataclasses.replace(LAKE.trough, depth_m=0.0)
    flat = dataclasses.replace(LAKE, relief_m=0.0, trough=trough)
    world = realise(dataclasses.replace(SCENARIO, lake=flat), np.random.default_rng(0))
    world = dataclasses.replace(world, start_position=np.array([0.0, 20.0, 10.0]))
    params = load_params()
    sim = Simulator(basin_world(world, params), params)
    for north, east in [(50.0, 50.0), (140.0, 60.0), (-80.0, -120.0)]:
        d, name = ray(sim, [north, east, 4.0], [0.0, 0.0, 1.0])
        assert name == "lake_bottom" and 4.0 + d == pytest.approx(flat.depth_m, abs=1e-3)


@pytest.mark.parametrize(
    "edit, line, why",
    [
        ("north_m: [300.0, -100.0]", "north_m", "north_m: [300, -100] is no extent"),
        ("cell_m: 1000.0", "cell_m", "cell_m: 1000 m is wider than the lake (300 m)"),
        ("hole_centre: [1000.0, 0.0]", "hole_centre", "the 4 m hole at north 1000 m is not"),
        ("hole_size_m: 1000.0", "hole_centre", "the 1000 m hole at north 0 m is not inside"),
        ("terrain_seed: -1", "terrain_seed", "terrain_seed: value -1 out of range [0, inf)"),
        # an audit: ±1000 km asked numpy for 116 TiB (a traceback), 3 km at 0.5 m took 83 s
        (
            "north_m: [-100.0, 100000.0]",
            "cell_m",
            "4 m cells over 30 km² are 1.88e+06 samples, beyond the 1e+06 a run builds in "
            "seconds: give cells of 5.48 m or more",
        ),
    ],
)
def test_a_lake_that_cannot_be_built_is_refused_at_its_field(tmp_path, edit, line, why):
    """An audit: these were MuJoCo's or numpy's tracebacks (exit 3), or a lake without ice."""
    from icedock.config import InputError
    from icedock.sim.scenario import scenario_path

    text = scenario_path("lake_under_ice").read_text()
    key = edit.split(":")[0]
    lines = text.splitlines()
    k = next(i for i, s in enumerate(lines) if s.strip().startswith(f"{key}:"))
    lines[k] = f"  {edit}"
    path = tmp_path / "lake.yaml"
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(InputError) as caught:
        load_scenario(str(path))
    (d,) = caught.value.diagnostics
    at = next(i for i, s in enumerate(lines) if s.strip().startswith(f"{line}:")) + 1
    assert why in d.message and d.line == at, d
