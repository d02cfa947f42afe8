# Example fault spec: every fault type once (docs/sensors.md describes each field).
# Times are simulation seconds; a fault without end_s lasts to the end of the run.
# Load with icedock.sim.faults.load_faults(path); errors name this file, line and column.
- {type: dvl_outlier, rate_hz: 0.02, magnitude_mps: 0.5, start_s: 30}
- {type: dvl_dropout, start_s: 200, end_s: 205}
- {type: pressure_drift, rate_hpa_per_h: 2.0}        # weather: +2 hPa/h, the whole run
- {type: usbl_outlier, probability: 0.05, magnitude_m: 3.0}
- {type: usbl_dropout, start_s: 100, end_s: 130}
- {type: sound_speed_error, mps: 15.0}                # base station assumes 1497 m/s in 1482 m/s water
- {type: marker_occlusion, ids: [3, 4], start_s: 400, end_s: 460}
- {type: tag_calibration_error, position_m: 0.02, angle_deg: 1.0, ids: all}
- {type: dock_calibration_error, lateral_m: 0.05, vertical_m: -0.03, yaw_deg: 1.5}
- {type: gyro_bias_step, deg_per_h: 5.0, axis: z, start_s: 300}
- {type: turbidity, visibility_m: 4.0, start_s: 500, end_s: 560}
- {type: current, velocity_mps: [0.05, -0.02, 0.0], start_s: 60, end_s: 240}
- {type: thruster_failure, thruster: surge_port, mode: stuck_at, value: 0.2, start_s: 600, end_s: 620}
- {type: snag, friction: 2.0, start_s: 700}
