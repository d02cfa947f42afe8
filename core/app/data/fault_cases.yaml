# The faults protocol (`icedock campaign --protocol faults`): each case flies its own series
# (10 sequences each, the paper's protocol) under its faults, for the whole series unless a
# window is given.  Magnitudes are stated here and quoted in docs/campaigns.md.
# Expected: no failure from DVL outliers, pressure drift, USBL outliers, current or
# turbidity; every snag and calibration catch detected (stuck_detected or score_abort, never
# stuck_undetected); a thruster failure ends in a safe, reported state; no false claim.
# Measured (docs/campaigns.md, "The faults campaign"): all of it; turbidity since the
# missions' MarkerVisibility waits for the centre tag until 2 m (acquire_range_m), as its 3 m
# visibility hides the tag where docking starts.
cases:
  - name: dvl_outliers        # one outlier ping in 20 (5 Hz DVL), 0.5 m/s each
    series: 1
    faults: [{type: dvl_outlier, rate_hz: 0.25, magnitude_mps: 0.5}]
  - name: pressure_drift      # weather far beyond a storm front: 120 hPa/h
    series: 1
    faults: [{type: pressure_drift, rate_hpa_per_h: 120.0}]
  - name: usbl_outliers       # one fix in 10 displaced 3 m
    series: 1
    faults: [{type: usbl_outlier, probability: 0.1, magnitude_m: 3.0}]
  - name: snag                # told dock 0.15 m off the side, arm friction 2.0
    series: 1
    faults: [{type: dock_calibration_error, lateral_m: 0.15}, {type: snag, friction: 2.0}]
  - name: dock_calibration    # told dock 0.35 m off the side: aims at the funnel's edge
    series: 1
    faults: [{type: dock_calibration_error, lateral_m: 0.35}]
  - name: thruster_failure    # port surge thruster dead from the second sequence on
    series: 1
    faults: [{type: thruster_failure, thruster: surge_port, mode: dead, start_s: 150.0}]
  - name: current             # 6 cm/s, steady
    series: 1
    faults: [{type: current, velocity_mps: [0.05, -0.03, 0.0]}]
  - name: turbidity           # 3 m visibility
    series: 1
    faults: [{type: turbidity, visibility_m: 3.0}]
