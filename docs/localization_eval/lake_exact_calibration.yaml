# lake_under_ice.yaml with every calibration exact: the vehicle and the USBL base are told the
# true tag, dock, transceiver and mounting poses.  An experiment, not a world (nothing is
# surveyed exactly): the survey flown here and in lake_under_ice shows what the calibration
# errors cost (docs/localization_eval.md).  Otherwise a copy of sim/scenarios/lake_under_ice.yaml.
#
# An ice-covered lake in the spirit of the paper's Abisko field site (sec. IV, Table I): 400 x 300
# m of fresh water 20 m deep on average (1 sigma 4 m of relief, 8 m at the shallowest), with a
# trough to 150 m where the DVL (75 m range) loses bottom lock, under 0.5 m of ice.  The vehicle
# was deployed through a 4 m hole at the NED origin; the dock hangs from the ice 5 m east of it,
# 2.5 m deep, facing north over the survey area, and the USBL transceiver hangs in the hole.  A
# weak current flows.  The bottom is a heightfield (sim/lake.py); the tag layout is the basin's.
name: lake_under_ice_exact_calibration
basin:                          # with a lake only the water's density and the air pressure count
  water_density: 1000.0
  atmospheric_pressure: 101325.0
lake:
  north_m: [-100.0, 300.0]
  east_m: [-150.0, 150.0]
  cell_m: 4.0
  depth_m: 20.0
  relief_m: 4.0
  min_depth_m: 8.0
  terrain_seed: 1
  trough: {centre: [140.0, 60.0], radius_m: 50.0, depth_m: 150.0}
  ice_thickness_m: 0.5
  hole_centre: [0.0, 0.0]
  hole_size_m: 4.0
dock:
  position: [0.0, 5.0, 2.5]     # docking goal (nose when docked), NED
  yaw_deg: 0.0                  # the dock's x axis (out of the dock) points north
usbl:
  position: [0.0, 0.0, 2.0]     # hung through the hole
  rpy_deg: [0.0, 0.0, 0.0]
# the basin's layout (sim/scenarios/basin.yaml): centre tag behind the end stop, ring on the panel
tags:
  - {id: 0, size: 0.20, position: [-0.027, 0.0, 0.0]}
  - {id: 1, size: 0.70, position: [1.783, 1.3000, 0.0000]}
  - {id: 2, size: 0.70, position: [1.783, 0.6500, 1.1258]}
  - {id: 3, size: 0.70, position: [1.783, -0.6500, 1.1258]}
  - {id: 4, size: 0.70, position: [1.783, -1.3000, 0.0000]}
  - {id: 5, size: 0.70, position: [1.783, -0.6500, -1.1258]}
  - {id: 6, size: 0.70, position: [1.783, 0.6500, -1.1258]}
calibration:                    # every sigma 0: told the truth
  sigma_position_m: 0.0
  sigma_angle_deg: 0.0
  usbl: {sigma_position_m: 0.0, sigma_angle_deg: 0.0}
  camera: {sigma_position_m: 0.0, sigma_angle_deg: 0.0}
  dvl: {sigma_position_m: 0.0, sigma_angle_deg: 0.0}
start: {docked: true}
starts:
  docked: {docked: true}
  front:                        # 4 m in front of the docking goal, facing the dock
    frame: dock
    position: [4.0, 0.0, 0.0]
    position_jitter_m: 0.1
    yaw_jitter_deg: 3.0
current:
  velocity_mps: [0.02, 0.01, 0.0]
  jitter_mps: 0.01
