main: Diamond
trees:
  Diamond:
    Sequence:
      - GoToWaypoint: {x: 4.0, y: 0.0, z: 1.0, yaw_deg: 0.0, name: north}
      - GoToWaypoint: {x: 0.0, y: 5.0, z: 3.0, yaw_deg: 90.0, yaw_mode: hold_yaw, name: east}
      - GoToWaypoint: {x: -5.0, y: 0.0, z: 5.0, yaw_deg: 180.0, name: south}
      - FollowPath:
          waypoints: [[0.0, -5.0, 3.0, -90.0], [3.0, -3.0, 2.0, 45.0]]
      - HoldPosition: {duration_s: 5.0}
