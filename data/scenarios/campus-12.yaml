# A bigger world for mapping the signs with the robot itself (signloc slam, docs/slam.md): twelve
# identical "Parking allowed" signs along a ~190 m drive with two loops. paper-5's robot,
# camera, odometry noise and slip (`extends`, docs/recording.md); its own twelve surveyed
# control points, 10 m x 7 m apart on a 4 x 3 grid labelled row by row:
#
#     y=14   A ---- B ---- C ---- D
#     y= 7   E ---- F ---- G ---- H
#     y= 0   I ---- J ---- K ---- L
#           x=0   x=10   x=20   x=30     (map frame: x east, y north, metres)
#
# Loop 1 is the perimeter, counter-clockwise (I J K L H D C B A E I, 88 m); loop 2 snakes
# through the middle row (I J F G K L H D A E I, 102 m), so most signs are seen again from a
# different place after tens of metres of odometry drift. Several signs face the same way
# (three face west, three north): their association cannot rest on the yaw alone.
extends: paper-5.yaml
name: campus-12

control_points:
  - {name: A, x_m: 0.0, y_m: 14.0}
  - {name: B, x_m: 10.0, y_m: 14.0}
  - {name: C, x_m: 20.0, y_m: 14.0}
  - {name: D, x_m: 30.0, y_m: 14.0}
  - {name: E, x_m: 0.0, y_m: 7.0}
  - {name: F, x_m: 10.0, y_m: 7.0}
  - {name: G, x_m: 20.0, y_m: 7.0}
  - {name: H, x_m: 30.0, y_m: 7.0}
  - {name: I, x_m: 0.0, y_m: 0.0}
  - {name: J, x_m: 10.0, y_m: 0.0}
  - {name: K, x_m: 20.0, y_m: 0.0}
  - {name: L, x_m: 30.0, y_m: 0.0}

path: [I, J, K, L, H, D, C, B, A, E, I, J, F, G, K, L, H, D, A, E, I]

# Sign {E} origins and the direction each face looks (yaw, counter-clockwise from east).
signs:
  - {x_m: 14.0, y_m: 2.5, z_m: 0.9, yaw_deg: 180}     # 0  between J and K, facing west
  - {x_m: 34.0, y_m: 2.5, z_m: 0.9, yaw_deg: 180}     # 1  east of L, facing west
  - {x_m: 27.5, y_m: 16.0, z_m: 0.9, yaw_deg: -90}    # 2  north-west of D, facing south
  - {x_m: 16.0, y_m: 11.5, z_m: 0.9, yaw_deg: 0}      # 3  inside, south of C, facing east
  - {x_m: -3.5, y_m: 16.0, z_m: 0.9, yaw_deg: -15}    # 4  north-west corner, facing east
  - {x_m: -2.5, y_m: -3.0, z_m: 0.9, yaw_deg: 70}     # 5  south-west corner, facing north
  - {x_m: 7.5, y_m: 10.5, z_m: 0.9, yaw_deg: -90}     # 6  inside, facing south (seen from J-F)
  - {x_m: 25.0, y_m: 9.0, z_m: 0.9, yaw_deg: 180}     # 7  inside, facing west (seen from F-G)
  - {x_m: 22.5, y_m: -3.5, z_m: 0.9, yaw_deg: 90}     # 8  south of K, facing north (from G-K)
  - {x_m: 32.0, y_m: 10.0, z_m: 0.9, yaw_deg: -110}   # 9  east of H, facing south-south-west
  - {x_m: 8.0, y_m: 12.0, z_m: 0.9, yaw_deg: 0}       # 10 inside, south of B, facing east
  - {x_m: -1.5, y_m: 3.0, z_m: 0.9, yaw_deg: 80}      # 11 west of E-I, facing north
