# The short docking of the default test suite: start 4 m in front of the dock, dock.
scenario: basin:front
main: Dock
trees:
  Dock:
    Sequence:
      - WaitForDockingCommand
      - StartDocking
      - ReactiveSequence:
          - DockingConditions: [MarkerVisibility, Glideslope]
          - DockingInProgress
      - ReactiveSequence:
          - DockingConditions: [MarkerVisibility]
          - FinishDocking
