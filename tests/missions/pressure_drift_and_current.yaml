# Issue 18's fault set: a 120 hPa/h atmospheric ramp (60x a storm front) and a steady current.
- {type: pressure_drift, rate_hpa_per_h: 120}
- {type: current, velocity_mps: [0.05, -0.03, 0.0]}
