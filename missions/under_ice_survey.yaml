# The paper's localization experiment (sec. IV, Table I, fig. 5) under simulated ice: the vehicle
# undocks, flies a lawnmower survey of six 200 m legs 40 m apart, 4 m deep (3.5 m below the ice),
# about 1.6 km in all with the transits, returns to the dock on its estimate, homes on USBL and
# the markers and docks with the paper's algorithm (basin_docking.yaml's DockWithRetries).  One
# leg crosses the lake's trough, where the DVL loses bottom lock.  Run it with a sensor log and
# evaluate the four aiding sets on it (docs/localization_eval.md):
#   icedock run under_ice_survey --seed 1 --log survey.mcap
#   icedock eval-localization survey.mcap --out survey_eval
scenario: lake_under_ice:docked
main: UnderIceSurvey
include:
  - basin_docking.yaml
trees:
  UnderIceSurvey:
    Sequence:
      - BackOut: {name: undock, distance_m: 3.0}
      # the survey's corners, [north, east, depth, heading on arrival] in NED: each corner turns
      # to the next leg
      - FollowPath:
          name: survey
          waypoints:
            - [40.0, -100.0, 4.0, 0.0]
            - [240.0, -100.0, 4.0, 90.0]
            - [240.0, -60.0, 4.0, 180.0]
            - [40.0, -60.0, 4.0, 90.0]
            - [40.0, -20.0, 4.0, 0.0]
            - [240.0, -20.0, 4.0, 90.0]
            - [240.0, 20.0, 4.0, 180.0]
            - [40.0, 20.0, 4.0, 90.0]
            - [40.0, 60.0, 4.0, 0.0]
            - [240.0, 60.0, 4.0, 90.0]
            - [240.0, 100.0, 4.0, 180.0]
            - [40.0, 100.0, 4.0, 180.0]
          frame: nav
          speed: 1.0
          tolerance_m: 1.0
          tolerance_yaw_deg: 10.0
          timeout_s: 3600.0
      - GoToWaypoint:
          name: home
          x: 10.0
          y: 0.0
          z: 2.5
          yaw_deg: 0.0
          frame: dock
          speed: 1.0
          tolerance_m: 0.5
          timeout_s: 600.0
      - SubTree: {id: DockWithRetries}
