# The paper's series (sec. V, fig. 7): 5 waypoints x 2 target depths = 10 sequences, each one
# undocking, flying to its waypoint, returning and docking, back to back on one estimate.
# Waypoints are in the dock frame (x out of the dock, y to its right, m), 7 m from the docking
# goal at -60 ... +60 deg off the axis; depths are the waypoint's depth below the surface, m.
# `icedock campaign --waypoints FILE` takes a file of this form.
waypoints:
  - {name: m60, x: 3.50, y: -6.06}
  - {name: m30, x: 6.06, y: -3.50}
  - {name: "0", x: 7.00, y: 0.00}
  - {name: p30, x: 6.06, y: 3.50}
  - {name: p60, x: 3.50, y: 6.06}
depths_m: [1.5, 3.5]
