# A 4 x 3 x 4 pallet (48 boxes) that configurations A-D all reach (SI units, yaw in deg).
# The paper's workspace (Section V.B angle ranges) is a thin crescent in the arm plane:
# over the stack's height (A13 from z = 1.03 to 1.07 m) only the radii 1.233-1.257 m are
# reachable, so the pallet is a miniature: its 3 columns run radially (along world x, the
# reach at theta1 = -90 deg) at 6 mm pitch, its 4 rows tangentially (world y) at 50 mm.
# The pick station is a quarter turn away (theta1 = 0, reach along +y).
name: pallet 4x3x4 (common workspace of A-D)
pick_m: [0.0, 1.245, 1.035]        # A13 gripping a box at the pick station [m]
pick_yaw_deg: 0.0                  # gripper yaw about world z at the pick [deg]
pallet_origin_m: [1.236, -0.1, 0.978]  # pallet corner on its top surface [m]
box_m: [0.05, 0.006, 0.008]        # box sides along the gripper's x, y, z as it holds the box [m];
                                   # placed at yaw -90 deg it stands 0.006 x 0.05 m (world x x y)
box_mass_kg: 10.0                  # box mass [kg] (--payload-kg overrides it)
rows: 4                            # along world y
columns: 3                         # along world x
layers: 4                          # along world z
approach_height_m: 0.02            # lift above the pick and above each place [m]
grip_dwell_s: 0.3                  # gripper closing [s]
release_dwell_s: 0.2               # gripper opening [s]
yaw_deg: -90.0                     # gripper yaw at every place [deg] (box turned with the arm)
