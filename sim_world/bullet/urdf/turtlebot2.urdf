<?xml version="1.0"?>
<!--
  Turtlebot2 / Kobuki-like differential-drive base for the pybullet world
  (sim_world/bullet_world.py).  Units: metres, kilograms, kg m^2.

  Frame base_link (REP-103): x forward, y left, z up; its origin lies on the
  ground, midway between the wheels, when the robot stands on flat ground.

  Shapes and masses (total 2.4 kg):
    base_link          cylinder r = 0.178, h = 0.10, bottom 0.02 above ground   2.00 kg
    wheel_left_link    cylinder r = 0.035, width 0.02, axle at y = +0.115       0.15 kg
    wheel_right_link   cylinder r = 0.035, width 0.02, axle at y = -0.115       0.15 kg
    caster_front_link  sphere r = 0.02 at x = +0.13, 1 mm above ground, frictionless  0.05 kg
    caster_rear_link   sphere r = 0.02 at x = -0.13, 1 mm above ground, frictionless  0.05 kg
  Wheel separation 0.23 m.  Inertias are those of the solid shapes about their
  centres of mass:
    cylinder (axis a):  I_aa = m r^2 / 2,  I_perp = m (3 r^2 + h^2) / 12
      base:   I_zz = 2.0 * 0.178^2 / 2                 = 3.1684e-2
              I_xx = I_yy = 2.0 (3 * 0.178^2 + 0.1^2) / 12 = 1.75087e-2
      wheel:  axis y: I_yy = 0.15 * 0.035^2 / 2          = 9.1875e-5
              I_xx = I_zz = 0.15 (3 * 0.035^2 + 0.02^2) / 12 = 5.09375e-5
    sphere:  I = 2 m r^2 / 5 = 0.4 * 0.05 * 0.02^2       = 8.0e-6
  The wheels turn about +y (joint axis 0 1 0): a positive wheel rate drives
  the robot forward.

  Contacts, chosen so that straight driving stays straight in Bullet:
  * each wheel's collision shape is a sphere of the wheel radius (the visual
    is the 0.02 m wide cylinder, the inertia the cylinder's): one contact point
    right under the axle.  Bullet's cylinder-plane manifold puts the wheels'
    contact points at different places across their width, the two wheels
    then carry different loads, and a robot accelerating at a heading not
    aligned with the world axes yawed by about 0.02 rad;
  * the frictionless casters stand 1 mm clear of the ground, so the robot
    rests on the two wheels and at most one caster (three points: the load is
    statically determinate and shared equally by the wheels) and pitches onto
    the other caster only when braking or accelerating.
-->
<robot name="turtlebot2">
  <link name="base_link">
    <inertial>
      <origin xyz="0 0 0.07" rpy="0 0 0"/>
      <mass value="2.0"/>
      <inertia ixx="1.75087e-2" ixy="0" ixz="0" iyy="1.75087e-2" iyz="0" izz="3.1684e-2"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.07" rpy="0 0 0"/>
      <geometry><cylinder radius="0.178" length="0.1"/></geometry>
      <material name="kobuki_grey"><color rgba="0.35 0.35 0.35 1"/></material>
    </visual>
    <collision>
      <origin xyz="0 0 0.07" rpy="0 0 0"/>
      <geometry><cylinder radius="0.178" length="0.1"/></geometry>
    </collision>
  </link>

  <link name="wheel_left_link">
    <contact><lateral_friction value="1.0"/></contact>
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.15"/>
      <inertia ixx="5.09375e-5" ixy="0" ixz="0" iyy="9.1875e-5" iyz="0" izz="5.09375e-5"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.035" length="0.02"/></geometry>
      <material name="wheel_black"><color rgba="0.05 0.05 0.05 1"/></material>
    </visual>
    <collision>
      <!-- a sphere of the wheel's radius: one contact point under the axle (see the header) -->
      <geometry><sphere radius="0.035"/></geometry>
    </collision>
  </link>
  <joint name="wheel_left_joint" type="continuous">
    <parent link="base_link"/>
    <child link="wheel_left_link"/>
    <origin xyz="0 0.115 0.035" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <dynamics damping="0.0" friction="0.0"/>
  </joint>

  <link name="wheel_right_link">
    <contact><lateral_friction value="1.0"/></contact>
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.15"/>
      <inertia ixx="5.09375e-5" ixy="0" ixz="0" iyy="9.1875e-5" iyz="0" izz="5.09375e-5"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.035" length="0.02"/></geometry>
      <material name="wheel_black"/>
    </visual>
    <collision>
      <!-- a sphere of the wheel's radius: one contact point under the axle (see the header) -->
      <geometry><sphere radius="0.035"/></geometry>
    </collision>
  </link>
  <joint name="wheel_right_joint" type="continuous">
    <parent link="base_link"/>
    <child link="wheel_right_link"/>
    <origin xyz="0 -0.115 0.035" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <dynamics damping="0.0" friction="0.0"/>
  </joint>

  <link name="caster_front_link">
    <contact>
      <lateral_friction value="0.0"/>
      <rolling_friction value="0.0"/>
      <spinning_friction value="0.0"/>
    </contact>
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.05"/>
      <inertia ixx="8.0e-6" ixy="0" ixz="0" iyy="8.0e-6" iyz="0" izz="8.0e-6"/>
    </inertial>
    <visual>
      <geometry><sphere radius="0.02"/></geometry>
      <material name="wheel_black"/>
    </visual>
    <collision>
      <geometry><sphere radius="0.02"/></geometry>
    </collision>
  </link>
  <joint name="caster_front_joint" type="fixed">
    <parent link="base_link"/>
    <child link="caster_front_link"/>
    <origin xyz="0.13 0 0.021" rpy="0 0 0"/>
  </joint>

  <link name="caster_rear_link">
    <contact>
      <lateral_friction value="0.0"/>
      <rolling_friction value="0.0"/>
      <spinning_friction value="0.0"/>
    </contact>
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.05"/>
      <inertia ixx="8.0e-6" ixy="0" ixz="0" iyy="8.0e-6" iyz="0" izz="8.0e-6"/>
    </inertial>
    <visual>
      <geometry><sphere radius="0.02"/></geometry>
      <material name="wheel_black"/>
    </visual>
    <collision>
      <geometry><sphere radius="0.02"/></geometry>
    </collision>
  </link>
  <joint name="caster_rear_joint" type="fixed">
    <parent link="base_link"/>
    <child link="caster_rear_link"/>
    <origin xyz="-0.13 0 0.021" rpy="0 0 0"/>
  </joint>
</robot>
