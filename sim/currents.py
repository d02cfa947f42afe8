"""The range of a water current, in a scenario and as a fault (one place for both)."""

# per component, m/s: 3 m/s (6 kn) is beyond any current an AUV docks in (the vehicle makes
# about 1 m/s); MuJoCo's integrator diverges on the drag of currents of a thousand
CURRENT_RANGE = {"min": -3.0, "max": 3.0, "unit": "m/s"}
