# Fitted by `cmrobot fit-inertia --grid 21 --report-grid 101 --sobol 64 --starts 4 --max-evaluations 600 --seed 2021` (cost 0.00302314, 279 evaluations).
# Free parameters and bounds: cmrobot/inertia/fit.py FIT_BOUNDS; targets: cmrobot/paper/targets.yaml; report: docs/fit_inertia.md.
# cmrobot parameter file: SI units (m, kg, Pa, kg/m^3), angles in deg; null = derived.
pedestal_height_m: 0.20529652168530563  # floor to the yaw pair A1
column_height_m: 0.6291568065470026  # A1 to the shoulder A2 (vertical column)
shoulder_forward_m: 0.1574114196582632  # horizontal offset of A2 from the yaw axis
big_arm_length_m: 0.4  # L_A6A9 = L_A2A4 (big arm)
forearm_length_m: 0.5  # L_A9A12 (forearm)
end_member_length_m: 0.24081836959748015  # L_A12A13 (end member, kept horizontal)
leveling_crank_m: 0.1  # L_A2A3 = L_A4A7 = L_A12A11 (vertical members)
big_arm_zero_deg: 0.0  # angle of A6A9 to the horizontal at theta2 = 0
elbow_zero_deg: -33.574161886714556  # angle of A9A12 relative to A6A9 at host thetaA3 = 0
lev_rod1_length_m: null  # L_A8A10 (= L_A6A9 for an ideal parallelogram)
lev_rod2_length_m: null  # L_A10A11 (= L_A9A12 for an ideal parallelogram)
b_crank_length_m: 0.12625796423176536  # L_B1B2 = L_A9B3
b_lever_angle_deg: 256.0  # direction of A9B3 relative to A9->A12
b_pivot_offset_m: 0.0  # L_A6B2: B2 behind the shoulder along the big arm's zero direction
b_rod_length_m: null  # L_B1B3 = L_A6A9 + L_A6B2
c_crank_length_m: 0.4498961013362661  # L_C1C2 = L_A6A5 (crank and big-arm tail)
c_pivot_drop_m: 0.3229461807017894  # C1 below A2 on the column (length of the bracket A2C1)
c_rod_length_m: null  # L_C2A5 = L_C1A6 (the coupler, vertical)
d_crank_length_m: 0.08605126977076995  # L_D1D2 = L_ID3 = L_JD4
d_crank_zero_deg: 105.0  # angle of D1D2 to the horizontal at theta4 = 0
d_idler_angle_deg: 14.0  # angle between the idler arms ID3 and IH
d_bevel_ratio: 2.0  # gripper angle per rad of crank J relative to the end member
d_rod1_length_m: null  # L_D2D3 (= L_A6A9)
d_rod2_length_m: null  # L_HD4 (= L_A9A12)
link_density_kgm3: 2700.0  # density of the links (6061-T6: 2700)
link_young_pa: 68900000000.0  # Young's modulus of the links
link_shear_pa: 26000000000.0  # shear modulus of the links
joint_density_kgm3: 7810.0  # density of the pins (bearing steel)
motor1_mass_kg: 2.079291072558316  # motor + reducer 1 (base yaw)
motor2_mass_kg: 2.092014526345711  # motor + reducer 2 (big arm)
motor3_mass_kg: 30.0  # motor + reducer 3 (forearm)
motor4_mass_kg: 5.2992518382658185  # motor + reducer 4 (end member / gripper)
motor_radius_m: 0.11158545210064616  # radius of a motor + reducer cylinder
reducer_stiffness_nm_per_rad: 100000.0  # torsional stiffness of a motor + reducer holding its joint (FEM)
motor_length_m: 0.29256346795961374  # length of a motor + reducer cylinder
gripper_length_m: 0.2  # gripper plate length
rated_payload_kg: 20.0  # rated payload at A13 (a box on the gripper plate); 20 kg: a 4-axis palletizer of ~1.1 m reach (ABB IRB 260: 30 kg at 1.53 m, scaled by reach) handling the 20-25 kg cases of manual-handling limits (ISO 11228-1: 25 kg reference mass)
# drives (motor side unless 'joint'): assumed catalogue class, not a measured drive: AC servos at 3000 rpm (314.16 rad/s) with the common 300 % peak overload (rated torque = power / speed: 2 kW 6.37 N m for motors 1-3, 400 W 1.27 N m for motor 4), low-inertia rotors of that class, RV reducers 81:1 (axes 1-3) and a 50:1 harmonic reducer (axis 4); joint acceleration and jerk limits of a palletizer of this size
motor1_max_speed_rad_s: 314.159  # motor 1: largest shaft speed (motor side)
motor1_rated_torque_nm: 6.37  # motor 1: continuous (rated) shaft torque (motor side)
motor1_peak_torque_nm: 19.1  # motor 1: peak shaft torque (motor side)
motor1_rotor_inertia_kgm2: 0.00013  # motor 1: rotor (+ reducer input) inertia (motor side)
motor1_reducer_ratio: 81.0  # motor 1: reducer ratio, motor turns per joint turn
joint1_max_accel_rad_s2: 8.0  # joint 1: largest acceleration the planner uses (link side)
joint1_max_jerk_rad_s3: 80.0  # joint 1: largest jerk the planner uses (link side)
motor2_max_speed_rad_s: 314.159  # motor 2: largest shaft speed (motor side)
motor2_rated_torque_nm: 6.37  # motor 2: continuous (rated) shaft torque (motor side)
motor2_peak_torque_nm: 19.1  # motor 2: peak shaft torque (motor side)
motor2_rotor_inertia_kgm2: 0.00013  # motor 2: rotor (+ reducer input) inertia (motor side)
motor2_reducer_ratio: 81.0  # motor 2: reducer ratio, motor turns per joint turn
joint2_max_accel_rad_s2: 8.0  # joint 2: largest acceleration the planner uses (link side)
joint2_max_jerk_rad_s3: 80.0  # joint 2: largest jerk the planner uses (link side)
motor3_max_speed_rad_s: 314.159  # motor 3: largest shaft speed (motor side)
motor3_rated_torque_nm: 6.37  # motor 3: continuous (rated) shaft torque (motor side)
motor3_peak_torque_nm: 19.1  # motor 3: peak shaft torque (motor side)
motor3_rotor_inertia_kgm2: 0.00013  # motor 3: rotor (+ reducer input) inertia (motor side)
motor3_reducer_ratio: 81.0  # motor 3: reducer ratio, motor turns per joint turn
joint3_max_accel_rad_s2: 8.0  # joint 3: largest acceleration the planner uses (link side)
joint3_max_jerk_rad_s3: 80.0  # joint 3: largest jerk the planner uses (link side)
motor4_max_speed_rad_s: 314.159  # motor 4: largest shaft speed (motor side)
motor4_rated_torque_nm: 1.27  # motor 4: continuous (rated) shaft torque (motor side)
motor4_peak_torque_nm: 3.82  # motor 4: peak shaft torque (motor side)
motor4_rotor_inertia_kgm2: 3e-05  # motor 4: rotor (+ reducer input) inertia (motor side)
motor4_reducer_ratio: 50.0  # motor 4: reducer ratio, motor turns per joint turn
joint4_max_accel_rad_s2: 15.0  # joint 4: largest acceleration the planner uses (link side)
joint4_max_jerk_rad_s3: 150.0  # joint 4: largest jerk the planner uses (link side)
pedestal_b_m: 0.4645049673005266  # pedestal section width along the pin axis
pedestal_h_m: 0.4642681451003201  # pedestal section height in the arm plane
pedestal_wall_m: 0.027703254323162885  # pedestal tube wall (0 = solid)
column_b_m: 0.13622882104350728  # column section width along the pin axis
column_h_m: 0.3028498893378079  # column section height in the arm plane
column_wall_m: 0.003262037380432258  # column tube wall (0 = solid)
big_arm_b_m: 0.13757986958580132  # big_arm section width along the pin axis
big_arm_h_m: 0.12151676780136358  # big_arm section height in the arm plane
big_arm_wall_m: 0.0015000129151344222  # big_arm tube wall (0 = solid)
forearm_b_m: 0.12633675069355824  # forearm section width along the pin axis
forearm_h_m: 0.1668712045684747  # forearm section height in the arm plane
forearm_wall_m: 0.006102698703326642  # forearm tube wall (0 = solid)
end_member_b_m: 0.06  # end_member section width along the pin axis
end_member_h_m: 0.06  # end_member section height in the arm plane
end_member_wall_m: 0.005  # end_member tube wall (0 = solid)
rod_b_m: 0.02  # rod section width along the pin axis
rod_h_m: 0.03  # rod section height in the arm plane
rod_wall_m: 0.0015  # rod tube wall (0 = solid)
crank_b_m: 0.07343926658665821  # crank section width along the pin axis
crank_h_m: 0.08347817911021174  # crank section height in the arm plane
crank_wall_m: 0.0  # crank tube wall (0 = solid)
gripper_b_m: 0.2  # gripper section width along the pin axis
gripper_h_m: 0.029506243245521892  # gripper section height in the arm plane
