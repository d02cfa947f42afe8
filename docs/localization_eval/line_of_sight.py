"""Where the full set's error over a logged run lies: along or across the line of sight from the
USBL transceiver, against range (docs/localization_eval.md, "What the numbers say").

    python docs/localization_eval/line_of_sight.py LOG

A heading error δψ of the transceiver's survey turns every fix about the transceiver, so it
puts the fixes R·δψ across the line of sight at range R (an error, truth − estimate, of −R·δψ).
With the track dead-reckoned from a dock next to the transceiver, that turn looks like the
track's own (the vehicle's heading error plus the DVL's yaw misalignment), so the filter cannot
learn it.  The script replays the log (aiding set `full`), splits the error against truth into
along- and across-track parts, fits the across-track part to R (beyond 50 m), and prints the
fitted angle beside the run's true δψ (from the log's evaluation-only calibration record) and
the error left once that rotation is taken out.
"""

import argparse
from pathlib import Path

import numpy as np
from icedock.app.replay import replay
from icedock.app.sensor_log import read_log


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("log", type=Path)
    log = read_log(ap.parse_args().log)
    cal = log.run["calibration"]
    errors = cal["truth_errors"]
    transceiver = np.asarray(cal["usbl_transceiver_told"]["position"]) - errors["usbl_position_m"]
    d_psi = errors["usbl_rotvec_rad"][2]
    r = replay(log, "full")
    error = (r.truth_position - r.position)[:, :2]
    sight = r.truth_position[:, :2] - transceiver[:2]
    rng = np.linalg.norm(sight, axis=1)
    along_u = sight / np.maximum(rng, 1e-9)[:, None]
    along = np.sum(error * along_u, axis=1)
    across = along_u[:, 0] * error[:, 1] - along_u[:, 1] * error[:, 0]
    far = rng > 50.0
    angle = float(np.linalg.lstsq(rng[far, None], across[far], rcond=None)[0][0])
    print(f"transceiver survey heading error (truth): {np.degrees(d_psi):+.4f} deg")
    print(f"across-track error / range beyond 50 m:    {np.degrees(angle):+.4f} deg")
    print(
        f"horizontal error mean {np.hypot(along, across).mean():.3f} m: along-track mean |.| "
        f"{np.abs(along).mean():.3f} m, across-track {np.abs(across).mean():.3f} m"
    )
    print(
        f"with the fitted rotation taken out: {np.hypot(along, across - angle * rng).mean():.3f} m"
    )
    print("| range (m) | steps | across-track mean (m) | along-track mean (m) | −R·δψ (m) |")
    print("| --- | --- | --- | --- | --- |")
    for lo, hi in [(0, 50), (50, 100), (100, 150), (150, 200), (200, 300)]:
        m = (rng >= lo) & (rng < hi)
        if m.any():
            print(
                f"| {lo}–{hi} | {m.sum()} | {across[m].mean():+.3f} | {along[m].mean():+.3f} | "
                f"{-rng[m].mean() * d_psi:+.3f} |"
            )


if __name__ == "__main__":
    main()
