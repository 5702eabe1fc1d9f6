# The cheap test space with the configuration as a discrete variable (A or D).
name: cheap test space, A or D
config: [A, D]
free:
  big_arm_h_m: [0.08, 0.16]
  forearm_wall_m: [0.002, 0.010]
objectives: [moving_mass_kg, grid_min_first_frequency_hz]
constraints: [payload]
evaluation:
  frequency_grid: 2
