# The dock pose the vehicle is told is 0.35 m off to the side of the true one: the vehicle aims
# at the funnel's edge and catches on its arms (docs/docking.md, "Stuck detection").
- {type: dock_calibration_error, lateral_m: 0.35}
