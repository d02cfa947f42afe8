# The default tests' short under-ice survey (about 270 m): under_ice_survey.yaml in small.
# Undock, two 80 m legs 40 m apart 4 m deep, home on the estimate, dock (basin_docking.yaml's
# DockWithRetries, on USBL and the markers).
scenario: lake_under_ice:docked
include: ../../missions/basin_docking.yaml
main: ShortSurvey
trees:
  ShortSurvey:
    Sequence:
      - BackOut: {distance_m: 3.0, name: undock}
      - FollowPath:
          name: survey
          speed: 1.0
          tolerance_m: 1.0
          tolerance_yaw_deg: 10.0
          timeout_s: 1200.0
          waypoints:
            - [30.0, -20.0, 4.0, 0.0]
            - [110.0, -20.0, 4.0, 90.0]
            - [110.0, 20.0, 4.0, 180.0]
            - [30.0, 20.0, 4.0, 180.0]
      - GoToWaypoint:
          {x: 10.0, y: 0.0, z: 2.5, yaw_deg: 0.0, frame: dock, speed: 1.0, tolerance_m: 0.5,
           timeout_s: 300.0, name: home}
      - SubTree: {id: DockWithRetries}
