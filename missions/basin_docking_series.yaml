# The paper's docking series (sec. V, fig. 7): 5 waypoints x 2 depths = 10 sequences back to
# back on one continuing estimate, each one undocking, visiting its waypoint, returning and
# docking (with the retries of basin_docking.yaml's DockWithRetries).  Campaigns run this.
# Waypoints are in the dock frame, 7 m from the docking goal at -60 ... +60 deg off the axis.
scenario: basin:docked
include: basin_docking.yaml
main: DockingSeries
trees:
  DockingSeries:
    Sequence:
      - SubTree: {id: UndockVisitDock, x: 3.50, y: -6.06, z: 1.5, name: seq01_shallow_m60}
      - SubTree: {id: UndockVisitDock, x: 6.06, y: -3.50, z: 1.5, name: seq02_shallow_m30}
      - SubTree: {id: UndockVisitDock, x: 7.00, y: 0.00, z: 1.5, name: seq03_shallow_0}
      - SubTree: {id: UndockVisitDock, x: 6.06, y: 3.50, z: 1.5, name: seq04_shallow_p30}
      - SubTree: {id: UndockVisitDock, x: 3.50, y: 6.06, z: 1.5, name: seq05_shallow_p60}
      - SubTree: {id: UndockVisitDock, x: 3.50, y: -6.06, z: 3.5, name: seq06_deep_m60}
      - SubTree: {id: UndockVisitDock, x: 6.06, y: -3.50, z: 3.5, name: seq07_deep_m30}
      - SubTree: {id: UndockVisitDock, x: 7.00, y: 0.00, z: 3.5, name: seq08_deep_0}
      - SubTree: {id: UndockVisitDock, x: 6.06, y: 3.50, z: 3.5, name: seq09_deep_p30}
      - SubTree: {id: UndockVisitDock, x: 3.50, y: 6.06, z: 3.5, name: seq10_deep_p60}
  UndockVisitDock:
    Sequence:
      - BackOut: {distance_m: 3.0, name: undock}
      - GoToWaypoint: {x: "{x}", y: "{y}", z: "{z}", yaw_deg: 0.0, frame: dock, name: visit}
      - SubTree: {id: DockWithRetries}
