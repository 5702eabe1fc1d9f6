# An example design space (6 parameters) for configuration D on the shipped pallet pattern:
# how thick the big arm and the forearm should be (section height and tube wall), how stiff a
# motor + reducer is worth paying for, and the forearm reducer's ratio (a higher ratio: less
# motor torque, but a lower joint speed, so slower travel). SI units as each name says.
name: D sections and reducers
config: D
free:
  big_arm_h_m: [0.08, 0.16]                    # big arm section height [m] (shipped 0.1215)
  big_arm_wall_m: [0.001, 0.006]               # big arm tube wall [m] (shipped 0.0015)
  forearm_h_m: [0.10, 0.20]                    # forearm section height [m] (shipped 0.1669)
  forearm_wall_m: [0.002, 0.010]               # forearm tube wall [m] (shipped 0.0061)
  reducer_stiffness_nm_per_rad:                # motor + reducer torsional stiffness [N m/rad]
    {lower: 3.0e+4, upper: 1.0e+6, unit: N m/rad}  # (shipped 1e5)
  motor3_reducer_ratio: [50.0, 100.0]          # forearm reducer, motor turns per joint turn (shipped 81)
objectives: [extreme_cycles_per_hour, extreme_peak_torque_share, moving_mass_kg, grid_min_first_frequency_hz]
constraints: [reach, ratings, payload]
evaluation:
  frequency_grid: 2        # the 4 corner poses of the (theta2, thetaA3) workspace
  tolerance_m: 1.0e-4      # A13 settled to 0.1 mm before the release [m]
  rate_hz: 500             # sampling rate of the legs [Hz]
  n_modes: 20              # modes of the flexible responses
  section_elements_per_area: 100  # the sections' warping mesh: 3 x faster than the library's 400,
                                  # objectives within 1.3e-4 of it (docs/design.md)
