# A snag while finishing: the dock pose the vehicle is told is 0.15 m off to the side, so its
# nose rides up a funnel arm after it has entered the funnel (FINISHING), and the arms' sliding
# friction is raised to 2.0, so the arm holds it there instead of guiding it in.
- {type: dock_calibration_error, lateral_m: 0.15}
- {type: snag, friction: 2.0}
