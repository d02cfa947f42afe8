# A docking mission whose FinishDocking claims COMPLETED 3 m in front of the dock: anywhere
# within 6 m of the goal and slower than 1 m/s for 1 s counts as docked.  The simulator sees no
# dock, so the run fails (tests/test_docking_runs.py).
scenario: basin:front
main: Dock
trees:
  Dock:
    Sequence:
      - WaitForDockingCommand
      - StartDocking
      - FinishDocking: {completion_distance: 6.0, still_speed: 1.0, still_time_s: 1.0}
