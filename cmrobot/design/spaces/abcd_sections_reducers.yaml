# An example design space where the configuration itself is a variable: where the motors go
# (the paper's A-D) together with how thick the arms are and how stiff the reducers are, on
# the shipped pallet pattern (5 parameters + the configuration = 6 design variables). The
# search's Pareto set tells which configurations are worth building for this pallet, and at
# which sections. SI units as each name says.
name: A-D, sections and reducers
config: [A, B, C, D]                           # a discrete variable: the index 0..3 of this list
free:
  big_arm_h_m: [0.08, 0.16]                    # big arm section height [m] (shipped 0.1215)
  big_arm_wall_m: [0.001, 0.006]               # big arm tube wall [m] (shipped 0.0015)
  forearm_h_m: [0.10, 0.20]                    # forearm section height [m] (shipped 0.1669)
  forearm_wall_m: [0.002, 0.010]               # forearm tube wall [m] (shipped 0.0061)
  reducer_stiffness_nm_per_rad:                # motor + reducer torsional stiffness [N m/rad]
    {lower: 3.0e+4, upper: 1.0e+6, unit: N m/rad}  # (shipped 1e5)
objectives: [extreme_cycles_per_hour, extreme_peak_torque_share, moving_mass_kg, grid_min_first_frequency_hz]
constraints: [reach, ratings, payload]
evaluation:
  frequency_grid: 2        # the 4 corner poses of the (theta2, thetaA3) workspace
  tolerance_m: 1.0e-4      # A13 settled to 0.1 mm before the release [m]
  rate_hz: 500             # sampling rate of the legs [Hz]
  n_modes: 20              # modes of the flexible responses
  section_elements_per_area: 100  # the sections' warping mesh: 3 x faster than the library's 400,
                                  # objectives within 1.3e-4 of it (docs/design.md)
