# The built-in test basin (in the spirit of DFKI's Maritime Exploration Hall basin): 20 x 20 x 8 m of
# fresh water, the docking station at the north wall facing south.  NED origin at the centre of
# the surface.  Dimensions of the dock are documented in docs/basin.md.
name: basin
basin:
  length: 20.0
  width: 20.0
  depth: 8.0
  water_density: 1000.0
  atmospheric_pressure: 101325.0
dock:
  position: [9.0, 0.0, 2.5]     # docking goal (nose when docked), NED
  yaw_deg: 180.0                # the dock's x axis (out of the dock) points south
  entrance_diameter: 0.95       # funnel mouth, 3.4x the 0.28 m hull
  radial_clearance: 0.03
  tube_length: 1.0
  funnel_length: 0.8
# Tag centres in the dock frame (x out of the dock, y, z down) as mounted: on the face panel (front
# at x = 1.78) and the back plate (front at x = -0.03); every tag faces out of the dock.  These are
# the true poses; the vehicle is told a calibration of them, off by a seeded draw of the sigmas below.
# Ring: six 0.70 m tags on the face panel at 1.3 m from the axis (for 5-10 m); centre: one 0.20 m
# tag on the back plate just behind the end stop, seen down the receptacle (for 0.5-5 m).
tags:
  - {id: 0, size: 0.20, position: [-0.027, 0.0, 0.0]}
  - {id: 1, size: 0.70, position: [1.783, 1.3000, 0.0000]}
  - {id: 2, size: 0.70, position: [1.783, 0.6500, 1.1258]}
  - {id: 3, size: 0.70, position: [1.783, -0.6500, 1.1258]}
  - {id: 4, size: 0.70, position: [1.783, -1.3000, 0.0000]}
  - {id: 5, size: 0.70, position: [1.783, -0.6500, -1.1258]}
  - {id: 6, size: 0.70, position: [1.783, 0.6500, -1.1258]}
calibration:                    # 1 sigma per axis (sim/scenario.py: Calibration)
  sigma_position_m: 0.02        # the tags and the dock, as the vehicle is told them
  sigma_angle_deg: 1.0
  usbl: {sigma_position_m: 0.02, sigma_angle_deg: 0.1}   # the transceiver's survey, on the dock
  camera: {sigma_position_m: 0.002, sigma_angle_deg: 0.2} # the camera's mounting on the hull
  dvl: {sigma_position_m: 0.0, sigma_angle_deg: 0.2}      # the DVL head's alignment
start:
  position: [0.0, 0.0, 1.5]
  yaw_deg: 0.0
  position_jitter_m: 0.3
  yaw_jitter_deg: 10.0
# named starts, chosen as "basin:NAME" (--scenario, or a mission's top-level 'scenario:')
starts:
  docked: {docked: true}          # the paper's sequences start and end in the dock
  front:                          # 4 m in front of the docking goal, facing the dock
    frame: dock
    position: [4.0, 0.0, 0.0]
    position_jitter_m: 0.1
    yaw_jitter_deg: 3.0
current:
  velocity_mps: [0.0, 0.0, 0.0]
  jitter_mps: 0.02
