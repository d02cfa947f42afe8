# The paper's occluded configuration (sec. V): every marker detection is withheld from
# localization and from the checks (run it with sim/fault_specs/occlude_all_tags.yaml, a
# marker_occlusion of every tag), and the docking conditions are reduced to the glideslope
# score while approaching and to none while finishing.  The vehicle starts in the dock, backs
# out, visits a fig. 7 waypoint, returns and docks blind, on dead reckoning with USBL; errors
# back out and retry as in basin_docking.yaml.  Completion is confirmed by the end-stop switch.
scenario: basin:docked
main: OccludedDocking
trees:
  OccludedDocking:
    Sequence:
      - BackOut: {name: undock, distance_m: 3.0}
      - GoToWaypoint: {name: visit, x: 6.06, y: 3.5, z: 1.5, yaw_deg: 0.0, frame: dock}
      - SubTree: {id: DockBlindWithRetries}
  DockBlindWithRetries:
    Fallback:
      - RecoveryNode:
          number_of_retries: 2
          children:
            - SubTree: {id: DockBlind}
            - BackOut: {name: back_out, distance_m: 2.5}
      - Sequence:
          name: give_up
          children:
            # out of the funnel first: a snag holds the nose against forward or sideways pulls
            - BackOut: {name: clear_dock, distance_m: 2.5}
            - GoToWaypoint: {name: safe_waypoint, x: 6.0, y: 0.0, z: 1.5, yaw_deg: 0.0, frame: dock}
            - AlwaysFailure
  DockBlind:
    Sequence:
      - GoToWaypoint: {name: approach, x: 4.0, y: 0.0, z: 2.5, yaw_deg: 0.0, frame: dock}
      - WaitForDockingCommand
      - StartDocking
      - ReactiveSequence:
          - DockingConditions:
              - Glideslope
          - DockingInProgress
      # the paper's finishing condition is the marker check alone; with every marker withheld
      # none is left (a glideslope check here, on a dead-reckoned estimate at the cone's apex,
      # aborted vehicles that were in the dock); stuck and timeout still apply
      - FinishDocking: {contact_share: 0.8}
