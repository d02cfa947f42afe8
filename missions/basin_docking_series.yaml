# The paper's docking series (sec. V, fig. 7): 5 waypoints x 2 depths = 10 sequences back to
# back on one continuing estimate, each one undocking, visiting its waypoint, returning and
# docking (with the retries of basin_docking.yaml's DockWithRetries).  Campaigns run this.
# Waypoints are in the dock frame, 7 m from the docking goal at -60 ... +60 deg off the axis.
scenario: basin:docked
main: DockingSeries
include:
  - basin_docking.yaml
trees:
  DockingSeries:
    Sequence:
      - SubTree: {name: seq01_shallow_m60, id: UndockVisitDock, x: 3.5, y: -6.06, z: 1.5}
      - SubTree: {name: seq02_shallow_m30, id: UndockVisitDock, x: 6.06, y: -3.5, z: 1.5}
      - SubTree: {name: seq03_shallow_0, id: UndockVisitDock, x: 7.0, y: 0.0, z: 1.5}
      - SubTree: {name: seq04_shallow_p30, id: UndockVisitDock, x: 6.06, y: 3.5, z: 1.5}
      - SubTree: {name: seq05_shallow_p60, id: UndockVisitDock, x: 3.5, y: 6.06, z: 1.5}
      - SubTree: {name: seq06_deep_m60, id: UndockVisitDock, x: 3.5, y: -6.06, z: 3.5}
      - SubTree: {name: seq07_deep_m30, id: UndockVisitDock, x: 6.06, y: -3.5, z: 3.5}
      - SubTree: {name: seq08_deep_0, id: UndockVisitDock, x: 7.0, y: 0.0, z: 3.5}
      - SubTree: {name: seq09_deep_p30, id: UndockVisitDock, x: 6.06, y: 3.5, z: 3.5}
      - SubTree: {name: seq10_deep_p60, id: UndockVisitDock, x: 3.5, y: 6.06, z: 3.5}
  UndockVisitDock:
    Sequence:
      - BackOut: {name: undock, distance_m: 3.0}
      - GoToWaypoint: {name: visit, x: '{x}', y: '{y}', z: '{z}', yaw_deg: 0.0, frame: dock}
      - SubTree: {id: DockWithRetries}
