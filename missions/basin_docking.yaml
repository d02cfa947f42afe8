# The README's main job: one of the paper's docking sequences in the built-in basin (sec. V).
# The vehicle starts in the dock, backs out, flies to a fig. 7 waypoint (30 deg off the dock
# axis, 7 m out, 1.5 m deep), returns in front of the dock and docks with the paper's algorithm
# (Algorithm 1, fig. 4), all on its own estimate.  A docking error (a condition score below its
# threshold, stuck, a timeout) backs the vehicle out and retries, twice; after that it backs out
# once more, goes to a safe waypoint in open water and the mission ends FAILURE (docs/docking.md).
scenario: basin:docked
main: BasinDocking
trees:
  BasinDocking:
    Sequence:
      - BackOut: {name: undock, distance_m: 3.0}
      - GoToWaypoint: {name: visit, x: 6.06, y: 3.5, z: 1.5, yaw_deg: 0.0, frame: dock}
      - SubTree: {id: DockWithRetries}
  DockWithRetries:
    Fallback:
      - RecoveryNode:
          number_of_retries: 2
          children:
            - SubTree: {id: Dock}
            - BackOut: {name: back_out, distance_m: 2.5}
      - Sequence:
          name: give_up
          children:
            # out of the funnel first: a snag holds the nose against forward or sideways pulls
            - BackOut: {name: clear_dock, distance_m: 2.5}
            - GoToWaypoint: {name: safe_waypoint, x: 6.0, y: 0.0, z: 1.5, yaw_deg: 0.0, frame: dock}
            - AlwaysFailure
  Dock:
    Sequence:
      - GoToWaypoint: {name: approach, x: 4.0, y: 0.0, z: 2.5, yaw_deg: 0.0, frame: dock}
      - WaitForDockingCommand
      - StartDocking
      - ReactiveSequence:
          # in turbid water the centre tag comes into view closer than the approach point:
          # approach on the estimate inside the glideslope, and have it in view by 2 m
          - DockingConditions:
              - MarkerVisibility: {acquire_range_m: 2.0}
              - Glideslope
          - DockingInProgress
      - ReactiveSequence:
          - DockingConditions:
              - MarkerVisibility
          - FinishDocking: {contact_share: 0.8}
