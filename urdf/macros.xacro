<?xml version="1.0"?>
<!-- Building blocks of the CM robot models. Conventions:
     * an arm member's frame has its origin on its proximal pin, local +y along the member
       towards the distal pin and local +x along the pin axis (world x at theta1 = 0);
     * pins are revolute joints about local x whose zero is the "zero pose" (all motor
       angles 0), so that every passive joint is 0 there;
     * inertials are computed here from the section and the density, never typed in;
     * named points are massless links on fixed joints (Pinocchio frames). -->
<robot xmlns:xacro="http://www.ros.org/wiki/xacro">

  <!-- inertial of a rectangular tube of length L along local y, outer b (x) by h (z),
       wall t (t = 0: solid), starting at local y = y0. Every number is arithmetic in the
       parameters (no Python "if"): cmrobot replays it for other parameter sets without
       running Xacro, so the hollow core is (b - 2t) times (t > 0), i.e. none when solid. -->
  <xacro:macro name="tube_inertial" params="L b h t rho y0:=0">
    <xacro:property name="bi" value="${(b - 2*t)*(t > 0)}"/>
    <xacro:property name="hi" value="${(h - 2*t)*(t > 0)}"/>
    <xacro:property name="mo" value="${rho*L*b*h}"/>
    <xacro:property name="mi" value="${rho*L*bi*hi}"/>
    <inertial>
      <origin xyz="0 ${y0 + L/2} 0" rpy="0 0 0"/>
      <mass value="${mo - mi}"/>
      <inertia ixx="${(mo*(L*L + h*h) - mi*(L*L + hi*hi))/12}" ixy="0" ixz="0"
               iyy="${(mo*(b*b + h*h) - mi*(bi*bi + hi*hi))/12}" iyz="0"
               izz="${(mo*(b*b + L*L) - mi*(bi*bi + L*L))/12}"/>
    </inertial>
  </xacro:macro>

  <!-- a member body: tube from its origin along +y -->
  <xacro:macro name="member" params="name L b h t rho rgba:='0.7 0.7 0.75 1'">
    <link name="${name}">
      <xacro:tube_inertial L="${L}" b="${b}" h="${h}" t="${t}" rho="${rho}"/>
      <visual>
        <origin xyz="0 ${L/2} 0" rpy="0 0 0"/>
        <geometry><box size="${b} ${L} ${h}"/></geometry>
        <material name="${name}_mat"><color rgba="${rgba}"/></material>
      </visual>
    </link>
  </xacro:macro>

  <!-- a rigid extension of a body (a lever, a lug): its own link on a fixed joint -->
  <xacro:macro name="extension" params="name parent xyz angle L b h t rho rgba:='0.7 0.7 0.75 1'">
    <xacro:member name="${name}" L="${L}" b="${b}" h="${h}" t="${t}" rho="${rho}" rgba="${rgba}"/>
    <joint name="${name}_fixed" type="fixed">
      <parent link="${parent}"/><child link="${name}"/>
      <origin xyz="${xyz}" rpy="${radians(angle)} 0 0"/>
    </joint>
  </xacro:macro>

  <!-- a named point (paper's kinematic pair or a loop-cut frame) -->
  <xacro:macro name="point" params="name parent xyz">
    <link name="${name}"/>
    <joint name="${name}_fixed" type="fixed">
      <parent link="${parent}"/><child link="${name}"/>
      <origin xyz="${xyz}" rpy="0 0 0"/>
    </joint>
  </xacro:macro>

  <!-- a pin about local x; angle = rotation of the child's zero-pose frame (deg) -->
  <xacro:macro name="pin" params="name parent child xyz angle">
    <joint name="${name}" type="revolute">
      <parent link="${parent}"/><child link="${child}"/>
      <origin xyz="${xyz}" rpy="${radians(angle)} 0 0"/>
      <axis xyz="1 0 0"/>
      <limit lower="${-2*pi}" upper="${2*pi}" effort="10000" velocity="10"/>
    </joint>
  </xacro:macro>

  <!-- a motor + reducer unit: solid cylinder (mass m, radius r, length l) on its drive
       axis ("x" or "z" of the carrying body), rigidly attached at xyz -->
  <xacro:macro name="motor" params="name parent xyz axis m r l">
    <xacro:property name="ia" value="${m*r*r/2}"/>
    <xacro:property name="it" value="${m*(3*r*r + l*l)/12}"/>
    <link name="${name}">
      <inertial>
        <origin xyz="0 0 0" rpy="0 0 0"/>
        <mass value="${m}"/>
        <xacro:if value="${axis == 'x'}">
          <inertia ixx="${ia}" ixy="0" ixz="0" iyy="${it}" iyz="0" izz="${it}"/>
        </xacro:if>
        <xacro:if value="${axis == 'z'}">
          <inertia ixx="${it}" ixy="0" ixz="0" iyy="${it}" iyz="0" izz="${ia}"/>
        </xacro:if>
      </inertial>
      <visual>
        <xacro:if value="${axis == 'x'}"><origin xyz="0 0 0" rpy="0 ${pi/2} 0"/></xacro:if>
        <xacro:if value="${axis == 'z'}"><origin xyz="0 0 0" rpy="0 0 0"/></xacro:if>
        <geometry><cylinder radius="${r}" length="${l}"/></geometry>
        <material name="${name}_mat"><color rgba="0.85 0.2 0.15 1"/></material>
      </visual>
    </link>
    <joint name="${name}_fixed" type="fixed">
      <parent link="${parent}"/><child link="${name}"/>
      <origin xyz="${xyz}" rpy="0 0 0"/>
    </joint>
  </xacro:macro>
</robot>
