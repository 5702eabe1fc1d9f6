# The shipped pallet_4x3x4 cut to its first column of two layers (2 boxes): the search tests' pattern.
name: two boxes of pallet_4x3x4
pick_m: [0.0, 1.245, 1.035]
pick_yaw_deg: 0.0
pallet_origin_m: [1.236, -0.1, 0.978]
box_m: [0.05, 0.006, 0.008]
box_mass_kg: 10.0
rows: 1
columns: 1
layers: 2
approach_height_m: 0.02
grip_dwell_s: 0.3
release_dwell_s: 0.2
yaw_deg: -90.0
