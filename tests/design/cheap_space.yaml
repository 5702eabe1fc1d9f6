# A cheap space for the search tests: no cycle objectives (an evaluation is the beam model
# and four modal analyses), so a search of a few generations runs in seconds.
name: cheap test space
config: D
free:
  big_arm_h_m: [0.08, 0.16]
  forearm_wall_m: [0.002, 0.010]
objectives: [moving_mass_kg, grid_min_first_frequency_hz]
constraints: [payload]
evaluation:
  frequency_grid: 2
