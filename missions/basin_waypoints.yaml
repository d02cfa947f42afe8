# The paper's fig. 7 waypoint pattern in the built-in basin: five waypoints around the dock at two
# depths, each visited and followed by a return to a point in front of the dock, flown on the
# vehicle's own estimate.  Coordinates are in the dock frame (x along the cone axis out of the
# dock, 7 m from the docking goal at -60 ... +60 degrees; yaw 0 faces the dock).
main: BasinWaypoints
trees:
  BasinWaypoints:
    Sequence:
      - SubTree: {name: wp_shallow_m60, id: VisitAndReturn, x: 3.5, y: -6.06, z: 1.5}
      - SubTree: {name: wp_shallow_m30, id: VisitAndReturn, x: 6.06, y: -3.5, z: 1.5}
      - SubTree: {name: wp_shallow_0, id: VisitAndReturn, x: 7.0, y: 0.0, z: 1.5}
      - SubTree: {name: wp_shallow_p30, id: VisitAndReturn, x: 6.06, y: 3.5, z: 1.5}
      - SubTree: {name: wp_shallow_p60, id: VisitAndReturn, x: 3.5, y: 6.06, z: 1.5}
      - SubTree: {name: wp_deep_m60, id: VisitAndReturn, x: 3.5, y: -6.06, z: 3.5}
      - SubTree: {name: wp_deep_m30, id: VisitAndReturn, x: 6.06, y: -3.5, z: 3.5}
      - SubTree: {name: wp_deep_0, id: VisitAndReturn, x: 7.0, y: 0.0, z: 3.5}
      - SubTree: {name: wp_deep_p30, id: VisitAndReturn, x: 6.06, y: 3.5, z: 3.5}
      - SubTree: {name: wp_deep_p60, id: VisitAndReturn, x: 3.5, y: 6.06, z: 3.5}
  VisitAndReturn:
    Sequence:
      - GoToWaypoint: {name: visit, x: '{x}', y: '{y}', z: '{z}', yaw_deg: 0.0, frame: dock}
      - GoToWaypoint: {name: return_to_dock, x: 5.0, y: 0.0, z: 2.5, yaw_deg: 0.0, frame: dock}
