# cmrobot default parameter set: geometry, sections, materials and motor masses of the
# CM palletizing robot (configurations A-D). SI units (m, kg, Pa, kg/m^3); angles in deg.
# Every key is documented (unit, meaning, allowed range) in cmrobot/params.py, which
# validates a parameter set before it is compiled. `null` means "derived": a
# parallelogram side defaults to the side it must equal (eq. 1-4 of the paper).
# The masses/sections marked (fit) are adjusted by `cmrobot fit-inertia`.

# --- layout (arm plane YOZ at theta1 = 0, reach along +y, z up) ---
pedestal_height_m: 0.45        # floor -> yaw pair A1
column_height_m: 0.75          # A1 -> shoulder A2 (vertical column, phi1 = pi/2)
shoulder_forward_m: 0.12       # horizontal offset of A2 from the yaw axis (+y)
big_arm_length_m: 1.05         # L_A6A9 = L_A2A4
forearm_length_m: 1.25         # L_A9A12
end_member_length_m: 0.25      # L_A12A13 (kept horizontal)
leveling_crank_m: 0.22         # L_A2A3 = L_A4A7 = L_A9A10 = L_A12A11 (vertical members)
big_arm_zero_deg: 0.0          # angle of A6A9 to the horizontal at theta2 = 0 (paper: phi2 = thetaA2)
elbow_zero_deg: -30.0          # angle of A9A12 relative to A6A9 at host thetaA3 = 0
lev_rod1_length_m: null        # L_A8A10 (= L_A3A7); null -> big_arm_length_m
lev_rod2_length_m: null        # L_A10A11; null -> forearm_length_m
# --- branch chain B (forearm motor moved to B2) ---
b_crank_length_m: 0.22         # L_B1B2 = L_A9B3
b_lever_angle_deg: 256.0       # direction of A9B3 relative to the forearm A9->A12
b_pivot_offset_m: 0.0          # L_A6B2: B2 lies this far behind the shoulder along the big arm's zero direction (0 = ideal)
b_rod_length_m: null           # L_B1B3 = L_A6A9 + L_A6B2 (paper eq. 2); null -> derived
# --- branch chain C (big-arm motor moved to C1) ---
c_crank_length_m: 0.22         # L_C1C2 = L_A6A5 (crank and big-arm tail)
c_pivot_drop_m: 0.30           # C1 lies this far below A2 on the column
c_rod_length_m: null           # L_C2A5 = L_C1A6; null -> c_pivot_drop_m
# --- branch chain D (end motor moved to D1) ---
d_crank_length_m: 0.15         # L_D1D2 = L_ID3 = L_JD4
d_crank_zero_deg: 105.0        # angle of D1D2 to the horizontal at theta4 = 0
d_idler_angle_deg: 14.0        # angle between the idler arms ID3 and IH
d_bevel_ratio: 2.0             # gripper angle = ratio * (rotation of crank J relative to the end member)
d_rod1_length_m: null          # L_D2D3; null -> big_arm_length_m
d_rod2_length_m: null          # L_HD4; null -> forearm_length_m
# --- sections: rectangular tubes (wall 0 = solid); b along the pin axis x, h in the arm plane ---
pedestal_b_m: 0.30
pedestal_h_m: 0.30
pedestal_wall_m: 0.010
column_b_m: 0.22
column_h_m: 0.22
column_wall_m: 0.008
big_arm_b_m: 0.10
big_arm_h_m: 0.16
big_arm_wall_m: 0.006
forearm_b_m: 0.08
forearm_h_m: 0.12
forearm_wall_m: 0.005
end_member_b_m: 0.06
end_member_h_m: 0.06
end_member_wall_m: 0.005
rod_b_m: 0.05
rod_h_m: 0.05
rod_wall_m: 0.005
crank_b_m: 0.05
crank_h_m: 0.08
crank_wall_m: 0.0
gripper_b_m: 0.20
gripper_h_m: 0.04
gripper_length_m: 0.20
# --- materials ---
link_density_kgm3: 2700.0      # 6061-T6 aluminium
link_young_pa: 68.9e9
link_shear_pa: 26.0e9
joint_density_kgm3: 7810.0     # bearing steel (GCr15) for pins in the FEM model
# --- motor + reducer units (point-like cylinders; axis along their drive axis) (fit) ---
motor1_mass_kg: 18.0
motor2_mass_kg: 14.0
motor3_mass_kg: 9.0
motor4_mass_kg: 4.0
motor_radius_m: 0.07
motor_length_m: 0.18
reducer_stiffness_nm_per_rad: 1.0e5  # torsional stiffness of a motor + reducer holding its joint (FEM)
