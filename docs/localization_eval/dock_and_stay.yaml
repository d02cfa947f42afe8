# basin_docking.yaml's mission, then a minute in the dock, pressed on the end stop
# (docs/localization_eval/still_in_the_dock.py reads how still the vehicle is there).
include: [../../missions/basin_docking.yaml]
scenario: basin:docked
main: DockAndStay
trees:
  DockAndStay:
    Sequence:
      - SubTree: {id: BasinDocking}
      - Sleep: {msec: 60000, name: stay_docked}
