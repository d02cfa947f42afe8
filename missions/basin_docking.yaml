# The README's main job: one of the paper's docking sequences in the built-in basin (sec. V).
# The vehicle starts in the dock, backs out, flies to a fig. 7 waypoint (30 deg off the dock
# axis, 7 m out, 1.5 m deep), returns in front of the dock and docks with the paper's algorithm
# (Algorithm 1, fig. 4), all on its own estimate.  A docking error (a condition score below its
# threshold, stuck, a timeout) backs the vehicle out and retries, twice; after that it goes to a
# safe waypoint in open water and the mission ends FAILURE.  See docs/docking.md.
scenario: basin:docked
main: BasinDocking
trees:
  BasinDocking:
    Sequence:
      - BackOut: {distance_m: 3.0, name: undock}
      - GoToWaypoint: {x: 6.06, y: 3.50, z: 1.5, yaw_deg: 0.0, frame: dock, name: visit}
      - SubTree: {id: DockWithRetries}
  DockWithRetries:
    Fallback:
      - RecoveryNode:
          number_of_retries: 2
          children:
            - SubTree: {id: Dock}
            - BackOut: {distance_m: 2.5, name: back_out}
      - Sequence:
          name: give_up
          children:
            - GoToWaypoint: {x: 6.0, y: 0.0, z: 1.5, yaw_deg: 0.0, frame: dock, name: safe_waypoint}
            - AlwaysFailure
  Dock:
    Sequence:
      - GoToWaypoint: {x: 4.0, y: 0.0, z: 2.5, yaw_deg: 0.0, frame: dock, name: approach}
      - WaitForDockingCommand
      - StartDocking
      - ReactiveSequence:
          # in turbid water the centre tag comes into view closer than the approach point:
          # approach on the estimate inside the glideslope, and have it in view by 2 m
          - DockingConditions: [{MarkerVisibility: {acquire_range_m: 2.0}}, Glideslope]
          - DockingInProgress
      - ReactiveSequence:
          - DockingConditions: [MarkerVisibility]
          - FinishDocking: {contact_share: 0.8}
