<?xml version="1.0"?>
<!-- The CM palletizing robot, configurations A (host) to D, built hierarchically:
     A = serial arm + passive leveling chain A5A8A10A11 (end member A12A13 horizontal);
     B = A + chain B (forearm motor moved from A4 to B2, eq. 2);
     C = B + chain C (big-arm motor moved from A2 to C1, eq. 3; it drives the big arm's tail A6A5);
     D = C + chain D (end motor moved from A13 to D1, eq. 4).
     args: config (A|B|C|D), params (path of a YAML parameter file, see
     urdf/params/default.yaml; cmrobot.rigid.params resolves the derived "null" entries).
     The <cmrobot> element declares the actuated joints theta1..theta4, the loop cuts
     (pairs of frames + type), the joint couplings, the host-angle map and the beam model
     of the flexible layer (members, clamp, lumped bodies, end point). -->
<robot name="cm_robot" xmlns:xacro="http://www.ros.org/wiki/xacro">
  <xacro:arg name="config" default="A"/>
  <xacro:arg name="params" default=""/>
  <xacro:include filename="$(find cmrobot_urdf)/macros.xacro"/>

  <xacro:property name="cfg" value="$(arg config)"/>
  <xacro:property name="p" value="${xacro.load_yaml('$(arg params)')}"/>
  <xacro:property name="withB" value="${cfg in ('B', 'C', 'D')}"/>
  <xacro:property name="withC" value="${cfg in ('C', 'D')}"/>
  <xacro:property name="withD" value="${cfg == 'D'}"/>
  <xacro:property name="rho" value="${p['link_density_kgm3']}"/>

  <!-- zero-pose member angles to the horizontal (deg) -->
  <xacro:property name="phiBA" value="${p['big_arm_zero_deg']}"/>
  <xacro:property name="phiFA" value="${p['big_arm_zero_deg'] + p['elbow_zero_deg']}"/>
  <xacro:property name="phiLev" value="${phiFA + p['b_lever_angle_deg']}"/>
  <xacro:property name="phiD" value="${p['d_crank_zero_deg']}"/>
  <xacro:property name="phiD2" value="${p['d_crank_zero_deg'] + p['d_idler_angle_deg']}"/>

  <xacro:property name="L1" value="${p['big_arm_length_m']}"/>
  <xacro:property name="L2" value="${p['forearm_length_m']}"/>
  <xacro:property name="L3" value="${p['end_member_length_m']}"/>
  <xacro:property name="e1" value="${p['leveling_crank_m']}"/>
  <xacro:property name="hc" value="${p['column_height_m']}"/>
  <xacro:property name="ys" value="${p['shoulder_forward_m']}"/>
  <xacro:property name="rB" value="${p['b_crank_length_m']}"/>
  <xacro:property name="rC" value="${p['c_crank_length_m']}"/>
  <xacro:property name="dC" value="${p['c_pivot_drop_m']}"/>
  <xacro:property name="rD" value="${p['d_crank_length_m']}"/>
  <xacro:property name="psi" value="${radians(p['d_idler_angle_deg'])}"/>
  <xacro:property name="mr" value="${p['motor_radius_m']}"/>
  <xacro:property name="ml" value="${p['motor_length_m']}"/>

  <!-- fixed base: pedestal and motor 1 (stator on the base) -->
  <link name="base_link"/>
  <xacro:extension name="pedestal" parent="base_link" xyz="0 0 0" angle="90"
      L="${p['pedestal_height_m']}" b="${p['pedestal_b_m']}" h="${p['pedestal_h_m']}"
      t="${p['pedestal_wall_m']}" rho="${rho}" rgba="0.35 0.35 0.4 1"/>
  <xacro:motor name="motor1" parent="base_link" xyz="0 0 ${p['pedestal_height_m']}" axis="z"
      m="${p['motor1_mass_kg']}" r="${mr}" l="${ml}"/>

  <!-- turntable (theta1 about world z through A1) -->
  <link name="turntable"/>
  <joint name="J_yaw" type="revolute">
    <parent link="base_link"/><child link="turntable"/>
    <origin xyz="0 0 ${p['pedestal_height_m']}" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="${-pi}" upper="${pi}" effort="10000" velocity="10"/>
  </joint>
  <xacro:point name="A1" parent="turntable" xyz="0 0 0"/>
  <xacro:extension name="column" parent="turntable" xyz="0 0 0" angle="90"
      L="${hc}" b="${p['column_b_m']}" h="${p['column_h_m']}" t="${p['column_wall_m']}" rho="${rho}"
      rgba="0.45 0.5 0.6 1"/>
  <xacro:extension name="shoulder_bracket" parent="turntable" xyz="0 0 ${hc}" angle="0"
      L="${ys}" b="${p['crank_b_m']}" h="${p['crank_h_m']}" t="${p['crank_wall_m']}" rho="${rho}"/>
  <xacro:point name="A2" parent="turntable" xyz="0 ${ys} ${hc}"/>
  <xacro:point name="A3" parent="turntable" xyz="0 ${ys} ${hc + e1}"/>
  <!-- vertical lug A2A3 of the turntable carrying the leveling rod pivot (phi1 = pi/2) -->
  <xacro:extension name="shoulder_lug" parent="turntable" xyz="0 ${ys} ${hc}" angle="90"
      L="${e1}" b="${p['crank_b_m']}" h="${p['crank_h_m']}" t="${p['crank_wall_m']}" rho="${rho}"/>

  <!-- big arm A6A9 (theta2 in A and B) -->
  <xacro:member name="big_arm" L="${L1}" b="${p['big_arm_b_m']}" h="${p['big_arm_h_m']}"
      t="${p['big_arm_wall_m']}" rho="${rho}" rgba="0.2 0.45 0.8 1"/>
  <xacro:pin name="J_shoulder" parent="turntable" child="big_arm" xyz="0 ${ys} ${hc}" angle="${phiBA}"/>
  <xacro:point name="A6" parent="big_arm" xyz="0 0 0"/>
  <xacro:point name="A4" parent="big_arm" xyz="0 ${L1} 0"/>

  <!-- forearm A9A12 (theta3 in A) -->
  <xacro:member name="forearm" L="${L2}" b="${p['forearm_b_m']}" h="${p['forearm_h_m']}"
      t="${p['forearm_wall_m']}" rho="${rho}" rgba="0.2 0.45 0.8 1"/>
  <xacro:pin name="J_elbow" parent="big_arm" child="forearm" xyz="0 ${L1} 0" angle="${p['elbow_zero_deg']}"/>
  <xacro:point name="A9" parent="forearm" xyz="0 0 0"/>
  <xacro:point name="A12" parent="forearm" xyz="0 ${L2} 0"/>

  <!-- leveling chain, stage 1: rod A8A10 parallel to A6A9, vertical A2A3 and A4A7 -->
  <xacro:member name="lev_rod1" L="${p['lev_rod1_length_m']}" b="${p['rod_b_m']}" h="${p['rod_h_m']}"
      t="${p['rod_wall_m']}" rho="${rho}" rgba="0.3 0.6 0.9 1"/>
  <xacro:pin name="J_lev_rod1" parent="turntable" child="lev_rod1" xyz="0 ${ys} ${hc + e1}" angle="${phiBA}"/>
  <xacro:point name="A8" parent="lev_rod1" xyz="0 0 0"/>
  <xacro:point name="A7" parent="lev_rod1" xyz="0 ${p['lev_rod1_length_m']} 0"/>
  <xacro:member name="elbow_plate" L="${e1}" b="${p['crank_b_m']}" h="${p['crank_h_m']}"
      t="${p['crank_wall_m']}" rho="${rho}" rgba="0.3 0.6 0.9 1"/>
  <xacro:pin name="J_elbow_plate" parent="big_arm" child="elbow_plate" xyz="0 ${L1} 0" angle="${90 - phiBA}"/>
  <xacro:point name="A10" parent="elbow_plate" xyz="0 ${e1} 0"/>

  <!-- leveling chain, stage 2: rod A10A11 parallel to A9A12 -->
  <xacro:member name="lev_rod2" L="${p['lev_rod2_length_m']}" b="${p['rod_b_m']}" h="${p['rod_h_m']}"
      t="${p['rod_wall_m']}" rho="${rho}" rgba="0.3 0.6 0.9 1"/>
  <xacro:pin name="J_lev_rod2" parent="elbow_plate" child="lev_rod2" xyz="0 ${e1} 0" angle="${phiFA - 90}"/>
  <xacro:point name="A11__lev_rod2" parent="lev_rod2" xyz="0 ${p['lev_rod2_length_m']} 0"/>

  <!-- end member A12A13 (horizontal) with its vertical lug A12A11, gripper (theta4 about z) -->
  <xacro:member name="end_member" L="${L3}" b="${p['end_member_b_m']}" h="${p['end_member_h_m']}"
      t="${p['end_member_wall_m']}" rho="${rho}" rgba="0.2 0.45 0.8 1"/>
  <xacro:pin name="J_wrist" parent="forearm" child="end_member" xyz="0 ${L2} 0" angle="${-phiFA}"/>
  <xacro:extension name="end_lug" parent="end_member" xyz="0 0 0" angle="90"
      L="${e1}" b="${p['crank_b_m']}" h="${p['crank_h_m']}" t="${p['crank_wall_m']}" rho="${rho}"/>
  <xacro:point name="A11" parent="end_member" xyz="0 0 ${e1}"/>
  <xacro:point name="A13" parent="end_member" xyz="0 ${L3} 0"/>
  <link name="gripper"/>
  <joint name="J_gripper" type="revolute">
    <parent link="end_member"/><child link="gripper"/>
    <origin xyz="0 ${L3} 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="${-2*pi}" upper="${2*pi}" effort="10000" velocity="10"/>
  </joint>
  <xacro:extension name="gripper_plate" parent="gripper"
      xyz="0 ${-p['gripper_length_m']/2} ${-p['gripper_h_m']}" angle="0"
      L="${p['gripper_length_m']}" b="${p['gripper_b_m']}" h="${p['gripper_h_m']}" t="0" rho="${rho}"
      rgba="0.25 0.25 0.25 1"/>

  <!-- branch chain B: crank B2B1 on the turntable, rod B1B3 parallel to A6A9, lever A9B3 -->
  <xacro:if value="${withB}">
    <xacro:property name="b_xyz" value="0 ${ys - p['b_pivot_offset_m']*cos(radians(phiBA))} ${hc - p['b_pivot_offset_m']*sin(radians(phiBA))}"/>
    <xacro:point name="B2" parent="turntable" xyz="${b_xyz}"/>
    <xacro:member name="b_crank" L="${rB}" b="${p['crank_b_m']}" h="${p['crank_h_m']}"
        t="${p['crank_wall_m']}" rho="${rho}" rgba="0.85 0.25 0.25 1"/>
    <xacro:pin name="J_b_crank" parent="turntable" child="b_crank" xyz="${b_xyz}" angle="${phiLev}"/>
    <xacro:point name="B1" parent="b_crank" xyz="0 ${rB} 0"/>
    <xacro:member name="b_rod" L="${p['b_rod_length_m']}" b="${p['rod_b_m']}" h="${p['rod_h_m']}"
        t="${p['rod_wall_m']}" rho="${rho}" rgba="0.85 0.25 0.25 1"/>
    <xacro:pin name="J_b_rod" parent="b_crank" child="b_rod" xyz="0 ${rB} 0" angle="${phiBA - phiLev}"/>
    <xacro:point name="B3__b_rod" parent="b_rod" xyz="0 ${p['b_rod_length_m']} 0"/>
    <xacro:extension name="b_lever" parent="forearm" xyz="0 0 0" angle="${p['b_lever_angle_deg']}"
        L="${rB}" b="${p['crank_b_m']}" h="${p['crank_h_m']}" t="${p['crank_wall_m']}" rho="${rho}"
        rgba="0.85 0.25 0.25 1"/>
    <xacro:point name="B3" parent="b_lever" xyz="0 ${rB} 0"/>
  </xacro:if>

  <!-- branch chain C: tail A6A5 of the big arm, crank C1C2 parallel to it on the column,
       coupler C2A5 parallel to C1A2 (vertical): the parallelogram C1-C2-A5-A6 -->
  <xacro:if value="${withC}">
    <xacro:extension name="c_tail" parent="big_arm" xyz="0 0 0" angle="180"
        L="${rC}" b="${p['crank_b_m']}" h="${p['crank_h_m']}" t="${p['crank_wall_m']}" rho="${rho}"
        rgba="0.2 0.7 0.3 1"/>
    <xacro:point name="A5" parent="c_tail" xyz="0 ${rC} 0"/>
    <xacro:point name="C1" parent="turntable" xyz="0 ${ys} ${hc - dC}"/>
    <!-- bracket A2C1 of the turntable carrying the relocated big-arm motor -->
    <xacro:extension name="c_bracket" parent="turntable" xyz="0 ${ys} ${hc}" angle="-90"
        L="${dC}" b="${p['crank_b_m']}" h="${p['crank_h_m']}" t="${p['crank_wall_m']}" rho="${rho}"
        rgba="0.2 0.7 0.3 1"/>
    <xacro:member name="c_crank" L="${rC}" b="${p['crank_b_m']}" h="${p['crank_h_m']}"
        t="${p['crank_wall_m']}" rho="${rho}" rgba="0.2 0.7 0.3 1"/>
    <xacro:pin name="J_c_crank" parent="turntable" child="c_crank" xyz="0 ${ys} ${hc - dC}" angle="${phiBA + 180}"/>
    <xacro:point name="C2" parent="c_crank" xyz="0 ${rC} 0"/>
    <xacro:member name="c_rod" L="${p['c_rod_length_m']}" b="${p['rod_b_m']}" h="${p['rod_h_m']}"
        t="${p['rod_wall_m']}" rho="${rho}" rgba="0.2 0.7 0.3 1"/>
    <xacro:pin name="J_c_rod" parent="c_crank" child="c_rod" xyz="0 ${rC} 0" angle="${90 - phiBA - 180}"/>
    <xacro:point name="A5__c_rod" parent="c_rod" xyz="0 ${p['c_rod_length_m']} 0"/>
  </xacro:if>

  <!-- branch chain D: crank D1D2, rod D2D3 parallel to A6A9, idler I (arms ID3, IH),
       rod HD4 parallel to A9A12, crank JD4 at the wrist; bevel gear to the gripper -->
  <xacro:if value="${withD}">
    <xacro:point name="D1" parent="turntable" xyz="0 ${ys} ${hc}"/>
    <xacro:member name="d_crank1" L="${rD}" b="${p['crank_b_m']}" h="${p['crank_h_m']}"
        t="${p['crank_wall_m']}" rho="${rho}" rgba="0.9 0.7 0.1 1"/>
    <xacro:pin name="J_d_crank1" parent="turntable" child="d_crank1" xyz="0 ${ys} ${hc}" angle="${phiD}"/>
    <xacro:point name="D2" parent="d_crank1" xyz="0 ${rD} 0"/>
    <xacro:member name="d_rod1" L="${p['d_rod1_length_m']}" b="${p['rod_b_m']}" h="${p['rod_h_m']}"
        t="${p['rod_wall_m']}" rho="${rho}" rgba="0.9 0.7 0.1 1"/>
    <xacro:pin name="J_d_rod1" parent="d_crank1" child="d_rod1" xyz="0 ${rD} 0" angle="${phiBA - phiD}"/>
    <xacro:point name="D3__d_rod1" parent="d_rod1" xyz="0 ${p['d_rod1_length_m']} 0"/>
    <xacro:member name="d_idler" L="${rD}" b="${p['crank_b_m']}" h="${p['crank_h_m']}"
        t="${p['crank_wall_m']}" rho="${rho}" rgba="0.9 0.7 0.1 1"/>
    <xacro:pin name="J_d_idler" parent="big_arm" child="d_idler" xyz="0 ${L1} 0" angle="${phiD - phiBA}"/>
    <xacro:point name="I" parent="d_idler" xyz="0 0 0"/>
    <xacro:point name="D3" parent="d_idler" xyz="0 ${rD} 0"/>
    <xacro:extension name="d_idler_arm2" parent="d_idler" xyz="0 0 0" angle="${p['d_idler_angle_deg']}"
        L="${rD}" b="${p['crank_b_m']}" h="${p['crank_h_m']}" t="${p['crank_wall_m']}" rho="${rho}"
        rgba="0.9 0.7 0.1 1"/>
    <xacro:point name="H" parent="d_idler" xyz="0 ${rD*cos(psi)} ${rD*sin(psi)}"/>
    <xacro:member name="d_rod2" L="${p['d_rod2_length_m']}" b="${p['rod_b_m']}" h="${p['rod_h_m']}"
        t="${p['rod_wall_m']}" rho="${rho}" rgba="0.9 0.7 0.1 1"/>
    <xacro:pin name="J_d_rod2" parent="d_idler" child="d_rod2" xyz="0 ${rD*cos(psi)} ${rD*sin(psi)}" angle="${phiFA - phiD}"/>
    <xacro:point name="D4__d_rod2" parent="d_rod2" xyz="0 ${p['d_rod2_length_m']} 0"/>
    <xacro:member name="d_crank3" L="${rD}" b="${p['crank_b_m']}" h="${p['crank_h_m']}"
        t="${p['crank_wall_m']}" rho="${rho}" rgba="0.9 0.7 0.1 1"/>
    <xacro:pin name="J_d_crank3" parent="forearm" child="d_crank3" xyz="0 ${L2} 0" angle="${phiD2 - phiFA}"/>
    <xacro:point name="J" parent="d_crank3" xyz="0 0 0"/>
    <xacro:point name="D4" parent="d_crank3" xyz="0 ${rD} 0"/>
  </xacro:if>

  <!-- motors 2-4 sit where this configuration puts them -->
  <xacro:if value="${withC}">
    <xacro:motor name="motor2" parent="turntable" xyz="0 ${ys} ${hc - dC}" axis="x" m="${p['motor2_mass_kg']}" r="${mr}" l="${ml}"/>
  </xacro:if>
  <xacro:unless value="${withC}">
    <xacro:motor name="motor2" parent="turntable" xyz="0 ${ys} ${hc}" axis="x" m="${p['motor2_mass_kg']}" r="${mr}" l="${ml}"/>
  </xacro:unless>
  <xacro:if value="${withB}">
    <xacro:motor name="motor3" parent="turntable" xyz="${b_xyz}" axis="x" m="${p['motor3_mass_kg']}" r="${mr}" l="${ml}"/>
  </xacro:if>
  <xacro:unless value="${withB}">
    <xacro:motor name="motor3" parent="big_arm" xyz="0 ${L1} 0" axis="x" m="${p['motor3_mass_kg']}" r="${mr}" l="${ml}"/>
  </xacro:unless>
  <xacro:if value="${withD}">
    <xacro:motor name="motor4" parent="turntable" xyz="0 ${ys} ${hc}" axis="x" m="${p['motor4_mass_kg']}" r="${mr}" l="${ml}"/>
  </xacro:if>
  <xacro:unless value="${withD}">
    <xacro:motor name="motor4" parent="end_member" xyz="0 ${L3} 0" axis="z" m="${p['motor4_mass_kg']}" r="${mr}" l="${ml}"/>
  </xacro:unless>

  <!-- what Pinocchio's URDF parser cannot express: actuation, loop cuts, couplings -->
  <cmrobot config="${cfg}">
    <actuated index="1" joint="J_yaw" motor="motor1" at="A1"/>
    <xacro:if value="${withC}"><actuated index="2" joint="J_c_crank" motor="motor2" at="C1"/></xacro:if>
    <xacro:unless value="${withC}"><actuated index="2" joint="J_shoulder" motor="motor2" at="A2"/></xacro:unless>
    <xacro:if value="${withB}"><actuated index="3" joint="J_b_crank" motor="motor3" at="B2"/></xacro:if>
    <xacro:unless value="${withB}"><actuated index="3" joint="J_elbow" motor="motor3" at="A4"/></xacro:unless>
    <xacro:if value="${withD}"><actuated index="4" joint="J_d_crank1" motor="motor4" at="D1"/></xacro:if>
    <xacro:unless value="${withD}"><actuated index="4" joint="J_gripper" motor="motor4" at="A13"/></xacro:unless>

    <closure name="leveling_stage1" type="point" frame1="A7" frame2="A10"/>
    <closure name="leveling_stage2" type="point" frame1="A11__lev_rod2" frame2="A11"/>
    <xacro:if value="${withB}"><closure name="chain_B" type="point" frame1="B3__b_rod" frame2="B3"/></xacro:if>
    <xacro:if value="${withC}"><closure name="chain_C" type="point" frame1="A5__c_rod" frame2="A5"/></xacro:if>
    <xacro:if value="${withD}">
      <closure name="chain_D_stage1" type="point" frame1="D3__d_rod1" frame2="D3"/>
      <closure name="chain_D_stage2" type="point" frame1="D4__d_rod2" frame2="D4"/>
      <closure name="chain_D_bevel" type="joint_coupling" offset="0">
        <term joint="J_gripper" coefficient="1"/>
        <term joint="J_d_crank3" coefficient="${-p['d_bevel_ratio']}"/>
        <term joint="J_wrist" coefficient="${p['d_bevel_ratio']}"/>
      </closure>
    </xacro:if>

    <!-- the beam model of the flexible layer (cmrobot.bridge): clamped at the yaw bearing A1
         (the pedestal and motor 1 below it are the rigid base); each member runs from its
         link's frame along the link's +y to its end frame, section <section>_b_m/_h_m/_wall_m,
         split into that many elements (D: 58, the paper's ~60); motors, reducers and the
         gripper are rigid bodies on the node at their frame; A13 is excited and observed -->
    <beam clamp="A1" end_point="A13">
      <member link="column" section="column" elements="3" end="shoulder_bracket"/>
      <member link="shoulder_bracket" section="crank" elements="1" end="A2"/>
      <member link="shoulder_lug" section="crank" elements="1" end="A3"/>
      <member link="big_arm" section="big_arm" elements="5" end="A4"/>
      <member link="forearm" section="forearm" elements="6" end="A12"/>
      <member link="lev_rod1" section="rod" elements="5" end="A7"/>
      <member link="elbow_plate" section="crank" elements="1" end="A10"/>
      <member link="lev_rod2" section="rod" elements="6" end="A11__lev_rod2"/>
      <member link="end_member" section="end_member" elements="2" end="A13"/>
      <member link="end_lug" section="crank" elements="1" end="A11"/>
      <lumped link="gripper_plate" at="A13"/>
      <xacro:if value="${withB}">
        <member link="b_crank" section="crank" elements="1" end="B1"/>
        <member link="b_rod" section="rod" elements="5" end="B3__b_rod"/>
        <member link="b_lever" section="crank" elements="1" end="B3"/>
        <lumped link="motor3" at="B2"/>
      </xacro:if>
      <xacro:unless value="${withB}"><lumped link="motor3" at="A4"/></xacro:unless>
      <xacro:if value="${withC}">
        <member link="c_tail" section="crank" elements="1" end="A5"/>
        <member link="c_bracket" section="crank" elements="1" end="C1"/>
        <member link="c_crank" section="crank" elements="1" end="C2"/>
        <member link="c_rod" section="rod" elements="2" end="A5__c_rod"/>
        <lumped link="motor2" at="C1"/>
      </xacro:if>
      <xacro:unless value="${withC}"><lumped link="motor2" at="A2"/></xacro:unless>
      <xacro:if value="${withD}">
        <member link="d_crank1" section="crank" elements="1" end="D2"/>
        <member link="d_rod1" section="rod" elements="5" end="D3__d_rod1"/>
        <member link="d_idler" section="crank" elements="1" end="D3"/>
        <member link="d_idler_arm2" section="crank" elements="1" end="H"/>
        <member link="d_rod2" section="rod" elements="6" end="D4__d_rod2"/>
        <member link="d_crank3" section="crank" elements="1" end="D4"/>
        <lumped link="motor4" at="D1"/>
      </xacro:if>
      <xacro:unless value="${withD}"><lumped link="motor4" at="A13"/></xacro:unless>
    </beam>

    <!-- motor angles = host_map @ host angles (thetaA1..thetaA4), rad per rad -->
    <xacro:if value="${withD}"><host_map rows="1 0 0 0; 0 1 0 0; 0 1 1 0; 0 0 0 ${1/p['d_bevel_ratio']}"/></xacro:if>
    <xacro:if value="${withB and not withD}"><host_map rows="1 0 0 0; 0 1 0 0; 0 1 1 0; 0 0 0 1"/></xacro:if>
    <xacro:unless value="${withB}"><host_map rows="1 0 0 0; 0 1 0 0; 0 0 1 0; 0 0 0 1"/></xacro:unless>
  </cmrobot>
</robot>
