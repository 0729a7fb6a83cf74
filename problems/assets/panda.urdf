<?xml version="1.0"?>
<!--
  tompc Panda (Franka Emika Panda / FER arm + Franka Hand), 7-DoF arm model.
  Written for tompc from published figures (collected in panda-facts.md); not copied
  from any other URDF. Units: m, rad, kg, kg*m^2, N*m, rad/s.

  SOURCES OF THE FIGURES
  * Kinematics (joint origins): Franka FCI docs, "Robot and interface specifications",
    Craig (modified) DH table (dh-parameters.csv in frankaemika/docs). Each DH row
    T = RotX(alpha) TransX(a) RotZ(theta) TransZ(d) is written as a joint origin
    xyz = (a, -d sin(alpha), d cos(alpha)), rpy = (alpha, 0, 0), axis 0 0 1, so every
    link frame panda_linkI is exactly DH frame I. Flange (panda_link8) = link7 * TransZ(0.107).
  * Hand and TCP: Franka Emika Panda product manual, mechanical data of the Hand:
    panda_hand = flange * RotZ(-pi/4); panda_tcp = panda_hand * TransZ(0.1034)
    (centre of the closed fingertips).
  * Joint limits (lower/upper position, velocity, effort): Franka FCI docs, "Limits for
    Panda" (control-parameters-joint-panda.csv), current table. Not in URDF, same source:
    ddq_max = 15, 7.5, 10, 12.5, 15, 20, 20 rad/s^2; dtau_max = 1000 N*m/s.
  * Inertial parameters of links 1-7: C. Gaz, M. Cognetti, A. Oliva, P. Robuffo Giordano,
    A. De Luca, "Dynamic Identification of the Franka Emika Panda Robot With Retrieval of
    Feasible Parameters Using Penalty-Based Optimization", IEEE RA-L 4(4):4147-4154, 2019,
    supplementary material (rev. 15 Oct 2019) Tables VIII and IX, estimate p-hat. CoM in
    the link (DH) frame, inertia about the CoM with axes parallel to the link frame.
    Link 1's c_z = -0.04762 and its Ixx, Iyy, Ixz, Iyz do not enter the joint-space
    dynamics ("don't care" in Gaz et al.); we take franka_ros's value for c_z as
    the reference models do.
  * panda_link0 inertial: franka_ros franka_description inertial.yaml (no effect on
    fixed-base dynamics).
  * panda_hand inertial: mass 0.73 kg, CoM (-0.01, 0, 0.03) in the hand frame,
    inertia diag(0.001, 0.0025, 0.0017): Franka product manual (as entered in Desk).
  * Fingers: 0.015 kg each, CoM at the finger joint origin (hand z = +0.0584),
    inertia diag(2.375e-6, 2.375e-6, 7.5e-7): franka_ros figures. The finger joints are
    FIXED here (closed, 0 m): the model is the 7-DoF arm. With the fingers locked at 0,
    this file has the same rigid-body dynamics as example-robot-data's panda.urdf
    (checked with Pinocchio 4.0.0 over 200 random states by
    multibody/tests/fixtures/gen_pinocchio.py: max |dM| 2.2e-15, |d rnea| 1.1e-14,
    |d aba| 1.9e-12, hand and TCP placements identical).
  * Collision primitives: the coarse self-collision volumes of franka_ros
    (franka_description/robots/common/franka_arm.xacro and franka_hand.xacro,
    "collision_capsule" radii/lengths/centres), which cover the real links; the
    link7 "knob" capsule is rotated by the pi/4 that franka_ros applies to link7_sc.
    The finger boxes are our own bounding boxes of the finger collision boxes of
    franka_hand.xacro.
  * Not modelled: joint friction (Gaz et al. Table I gives a sigmoid model), motor
    armature (MuJoCo Menagerie adds 0.1 on every joint), joint damping.

  COLLISION ENCODING (capsules)
  URDF 1.0 has no capsule element (urdfdom accepts <capsule> only with
  robot version="1.1"; older parsers reject or drop it). Each capsule is therefore
  written as the exact union of a <cylinder> (radius r, length l = distance between
  the two sphere centres) and two end <sphere>s of radius r at the cylinder's ends.
  The three <collision> elements of one capsule carry the names
  "capsule:LABEL:cylinder", "capsule:LABEL:cap_a", "capsule:LABEL:cap_b", and each
  capsule is preceded by a comment giving its radius, segment length and axis in the
  link frame. A reader may either use the three primitives as they are (the union is
  the capsule) or recognise the name pattern and build one capsule (segment from
  cap_a centre to cap_b centre, radius r). Boxes are named "box:LABEL".
-->

<robot name="panda">
  <link name="panda_link0">
    <inertial>
      <origin xyz="-0.041018 -0.00014 0.049974" rpy="0 0 0"/>
      <mass value="0.629769"/>
      <inertia ixx="0.00315" ixy="8.2904e-07" ixz="0.00015" iyy="0.00388" iyz="8.2299e-06" izz="0.004285"/>
    </inertial>
    <!-- capsule "base": radius 0.06, segment length 0.03 between sphere centres, axis (1.0 0 0) -->
    <collision name="capsule:base:cylinder">
      <origin xyz="-0.075 0 0.06" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.06" length="0.03"/></geometry>
    </collision>
    <collision name="capsule:base:cap_a">
      <origin xyz="-0.06 0 0.06" rpy="0 0 0"/>
      <geometry><sphere radius="0.06"/></geometry>
    </collision>
    <collision name="capsule:base:cap_b">
      <origin xyz="-0.09 0 0.06" rpy="0 0 0"/>
      <geometry><sphere radius="0.06"/></geometry>
    </collision>
  </link>
  <link name="panda_link1">
    <inertial>
      <origin xyz="0.003875 0.002081 -0.04762" rpy="0 0 0"/>
      <mass value="4.970684"/>
      <inertia ixx="0.70337" ixy="-0.000139" ixz="0.006772" iyy="0.70661" iyz="0.019169" izz="0.009117"/>
    </inertial>
    <!-- capsule "link1": radius 0.06, segment length 0.283 between sphere centres, axis (0 0 1.0) -->
    <collision name="capsule:link1:cylinder">
      <origin xyz="0 0 -0.1915" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.283"/></geometry>
    </collision>
    <collision name="capsule:link1:cap_a">
      <origin xyz="0 0 -0.05" rpy="0 0 0"/>
      <geometry><sphere radius="0.06"/></geometry>
    </collision>
    <collision name="capsule:link1:cap_b">
      <origin xyz="0 0 -0.333" rpy="0 0 0"/>
      <geometry><sphere radius="0.06"/></geometry>
    </collision>
  </link>
  <link name="panda_link2">
    <inertial>
      <origin xyz="-0.003141 -0.02872 0.003495" rpy="0 0 0"/>
      <mass value="0.646926"/>
      <inertia ixx="0.007962" ixy="-0.003925" ixz="0.010254" iyy="0.02811" iyz="0.000704" izz="0.025995"/>
    </inertial>
    <!-- capsule "link2": radius 0.06, segment length 0.12 between sphere centres, axis (0 0 1.0) -->
    <collision name="capsule:link2:cylinder">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.12"/></geometry>
    </collision>
    <collision name="capsule:link2:cap_a">
      <origin xyz="0 0 0.06" rpy="0 0 0"/>
      <geometry><sphere radius="0.06"/></geometry>
    </collision>
    <collision name="capsule:link2:cap_b">
      <origin xyz="0 0 -0.06" rpy="0 0 0"/>
      <geometry><sphere radius="0.06"/></geometry>
    </collision>
  </link>
  <link name="panda_link3">
    <inertial>
      <origin xyz="0.027518 0.039252 -0.066502" rpy="0 0 0"/>
      <mass value="3.228604"/>
      <inertia ixx="0.037242" ixy="-0.004761" ixz="-0.011396" iyy="0.036155" iyz="-0.012805" izz="0.01083"/>
    </inertial>
    <!-- capsule "link3": radius 0.06, segment length 0.15 between sphere centres, axis (0 0 1.0) -->
    <collision name="capsule:link3:cylinder">
      <origin xyz="0 0 -0.145" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.15"/></geometry>
    </collision>
    <collision name="capsule:link3:cap_a">
      <origin xyz="0 0 -0.07" rpy="0 0 0"/>
      <geometry><sphere radius="0.06"/></geometry>
    </collision>
    <collision name="capsule:link3:cap_b">
      <origin xyz="0 0 -0.22" rpy="0 0 0"/>
      <geometry><sphere radius="0.06"/></geometry>
    </collision>
  </link>
  <link name="panda_link4">
    <inertial>
      <origin xyz="-0.05317 0.104419 0.027454" rpy="0 0 0"/>
      <mass value="3.587895"/>
      <inertia ixx="0.025853" ixy="0.007796" ixz="-0.001332" iyy="0.019552" iyz="0.008641" izz="0.028323"/>
    </inertial>
    <!-- capsule "link4": radius 0.06, segment length 0.12 between sphere centres, axis (0 0 1.0) -->
    <collision name="capsule:link4:cylinder">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.12"/></geometry>
    </collision>
    <collision name="capsule:link4:cap_a">
      <origin xyz="0 0 0.06" rpy="0 0 0"/>
      <geometry><sphere radius="0.06"/></geometry>
    </collision>
    <collision name="capsule:link4:cap_b">
      <origin xyz="0 0 -0.06" rpy="0 0 0"/>
      <geometry><sphere radius="0.06"/></geometry>
    </collision>
  </link>
  <link name="panda_link5">
    <inertial>
      <origin xyz="-0.011953 0.041065 -0.038437" rpy="0 0 0"/>
      <mass value="1.225946"/>
      <inertia ixx="0.035549" ixy="-0.002117" ixz="-0.004037" iyy="0.029474" iyz="0.000229" izz="0.008627"/>
    </inertial>
    <!-- capsule "link5_main": radius 0.06, segment length 0.1 between sphere centres, axis (0 0 1.0) -->
    <collision name="capsule:link5_main:cylinder">
      <origin xyz="0 0 -0.26" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.1"/></geometry>
    </collision>
    <collision name="capsule:link5_main:cap_a">
      <origin xyz="0 0 -0.21" rpy="0 0 0"/>
      <geometry><sphere radius="0.06"/></geometry>
    </collision>
    <collision name="capsule:link5_main:cap_b">
      <origin xyz="0 0 -0.31" rpy="0 0 0"/>
      <geometry><sphere radius="0.06"/></geometry>
    </collision>
    <!-- capsule "link5_strut": radius 0.025, segment length 0.14 between sphere centres, axis (0 0 1.0) -->
    <collision name="capsule:link5_strut:cylinder">
      <origin xyz="0 0.08 -0.13" rpy="0 0 0"/>
      <geometry><cylinder radius="0.025" length="0.14"/></geometry>
    </collision>
    <collision name="capsule:link5_strut:cap_a">
      <origin xyz="0 0.08 -0.06" rpy="0 0 0"/>
      <geometry><sphere radius="0.025"/></geometry>
    </collision>
    <collision name="capsule:link5_strut:cap_b">
      <origin xyz="0 0.08 -0.2" rpy="0 0 0"/>
      <geometry><sphere radius="0.025"/></geometry>
    </collision>
  </link>
  <link name="panda_link6">
    <inertial>
      <origin xyz="0.060149 -0.014117 -0.010517" rpy="0 0 0"/>
      <mass value="1.666555"/>
      <inertia ixx="0.001964" ixy="0.000109" ixz="-0.001158" iyy="0.004354" iyz="0.000341" izz="0.005433"/>
    </inertial>
    <!-- capsule "link6": radius 0.05, segment length 0.08 between sphere centres, axis (0 0 1.0) -->
    <collision name="capsule:link6:cylinder">
      <origin xyz="0 0 -0.03" rpy="0 0 0"/>
      <geometry><cylinder radius="0.05" length="0.08"/></geometry>
    </collision>
    <collision name="capsule:link6:cap_a">
      <origin xyz="0 0 0.01" rpy="0 0 0"/>
      <geometry><sphere radius="0.05"/></geometry>
    </collision>
    <collision name="capsule:link6:cap_b">
      <origin xyz="0 0 -0.07" rpy="0 0 0"/>
      <geometry><sphere radius="0.05"/></geometry>
    </collision>
  </link>
  <link name="panda_link7">
    <inertial>
      <origin xyz="0.010517 -0.004252 0.061597" rpy="0 0 0"/>
      <mass value="0.735522"/>
      <inertia ixx="0.012516" ixy="-0.000428" ixz="-0.001196" iyy="0.010027" iyz="-0.000741" izz="0.004815"/>
    </inertial>
    <!-- capsule "link7_main": radius 0.04, segment length 0.14 between sphere centres, axis (0 0 1.0) -->
    <collision name="capsule:link7_main:cylinder">
      <origin xyz="0 0 0.01" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04" length="0.14"/></geometry>
    </collision>
    <collision name="capsule:link7_main:cap_a">
      <origin xyz="0 0 0.08" rpy="0 0 0"/>
      <geometry><sphere radius="0.04"/></geometry>
    </collision>
    <collision name="capsule:link7_main:cap_b">
      <origin xyz="0 0 -0.06" rpy="0 0 0"/>
      <geometry><sphere radius="0.04"/></geometry>
    </collision>
    <!-- capsule "link7_knob": radius 0.03, segment length 0.01 between sphere centres, axis (0.707106781187 0.707106781187 0) -->
    <collision name="capsule:link7_knob:cylinder">
      <origin xyz="0.042426406871 0.042426406871 0.082" rpy="0 1.5707963267948966 0.7853981633974483"/>
      <geometry><cylinder radius="0.03" length="0.01"/></geometry>
    </collision>
    <collision name="capsule:link7_knob:cap_a">
      <origin xyz="0.045961940777 0.045961940777 0.082" rpy="0 0 0"/>
      <geometry><sphere radius="0.03"/></geometry>
    </collision>
    <collision name="capsule:link7_knob:cap_b">
      <origin xyz="0.038890872965 0.038890872965 0.082" rpy="0 0 0"/>
      <geometry><sphere radius="0.03"/></geometry>
    </collision>
  </link>
  <link name="panda_link8"/>
  <link name="panda_hand">
    <inertial>
      <origin xyz="-0.01 0 0.03" rpy="0 0 0"/>
      <mass value="0.73"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.0025" iyz="0" izz="0.0017"/>
    </inertial>
    <!-- capsule "hand_body": radius 0.04, segment length 0.1 between sphere centres, axis (0 -1.0 0) -->
    <collision name="capsule:hand_body:cylinder">
      <origin xyz="0 0 0.04" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.04" length="0.1"/></geometry>
    </collision>
    <collision name="capsule:hand_body:cap_a">
      <origin xyz="0 -0.05 0.04" rpy="0 0 0"/>
      <geometry><sphere radius="0.04"/></geometry>
    </collision>
    <collision name="capsule:hand_body:cap_b">
      <origin xyz="0 0.05 0.04" rpy="0 0 0"/>
      <geometry><sphere radius="0.04"/></geometry>
    </collision>
    <!-- capsule "hand_fingerbase": radius 0.02, segment length 0.1 between sphere centres, axis (0 -1.0 0) -->
    <collision name="capsule:hand_fingerbase:cylinder">
      <origin xyz="0 0 0.1" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.02" length="0.1"/></geometry>
    </collision>
    <collision name="capsule:hand_fingerbase:cap_a">
      <origin xyz="0 -0.05 0.1" rpy="0 0 0"/>
      <geometry><sphere radius="0.02"/></geometry>
    </collision>
    <collision name="capsule:hand_fingerbase:cap_b">
      <origin xyz="0 0.05 0.1" rpy="0 0 0"/>
      <geometry><sphere radius="0.02"/></geometry>
    </collision>
  </link>
  <link name="panda_leftfinger">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.015"/>
      <inertia ixx="2.375e-06" ixy="0" ixz="0" iyy="2.375e-06" iyz="0" izz="7.5e-07"/>
    </inertial>
    <collision name="box:leftfinger">
      <origin xyz="0 0.013 0.034" rpy="0 0 0"/>
      <geometry><box size="0.022 0.026 0.068"/></geometry>
    </collision>
  </link>
  <link name="panda_rightfinger">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.015"/>
      <inertia ixx="2.375e-06" ixy="0" ixz="0" iyy="2.375e-06" iyz="0" izz="7.5e-07"/>
    </inertial>
    <collision name="box:rightfinger">
      <origin xyz="0 0.013 0.034" rpy="0 0 0"/>
      <geometry><box size="0.022 0.026 0.068"/></geometry>
    </collision>
  </link>
  <link name="panda_tcp"/>
  <!-- DH row 1: a=0, d=0.333, alpha=0 -->
  <joint name="panda_joint1" type="revolute">
    <parent link="panda_link0"/>
    <child link="panda_link1"/>
    <origin xyz="0 0 0.333" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.8973" upper="2.8973" effort="87.0" velocity="2.175"/>
  </joint>
  <!-- DH row 2: a=0, d=0, alpha=-pi/2 -->
  <joint name="panda_joint2" type="revolute">
    <parent link="panda_link1"/>
    <child link="panda_link2"/>
    <origin xyz="0 0 0" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.7628" upper="1.7628" effort="87.0" velocity="2.175"/>
  </joint>
  <!-- DH row 3: a=0, d=0.316, alpha=+pi/2 -->
  <joint name="panda_joint3" type="revolute">
    <parent link="panda_link2"/>
    <child link="panda_link3"/>
    <origin xyz="0 -0.316 0" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.8973" upper="2.8973" effort="87.0" velocity="2.175"/>
  </joint>
  <!-- DH row 4: a=0.0825, d=0, alpha=+pi/2 -->
  <joint name="panda_joint4" type="revolute">
    <parent link="panda_link3"/>
    <child link="panda_link4"/>
    <origin xyz="0.0825 0 0" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.0718" upper="-0.0698" effort="87.0" velocity="2.175"/>
  </joint>
  <!-- DH row 5: a=-0.0825, d=0.384, alpha=-pi/2 -->
  <joint name="panda_joint5" type="revolute">
    <parent link="panda_link4"/>
    <child link="panda_link5"/>
    <origin xyz="-0.0825 0.384 0" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.8973" upper="2.8973" effort="12.0" velocity="2.61"/>
  </joint>
  <!-- DH row 6: a=0, d=0, alpha=+pi/2 -->
  <joint name="panda_joint6" type="revolute">
    <parent link="panda_link5"/>
    <child link="panda_link6"/>
    <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.0175" upper="3.7525" effort="12.0" velocity="2.61"/>
  </joint>
  <!-- DH row 7: a=0.088, d=0, alpha=+pi/2 -->
  <joint name="panda_joint7" type="revolute">
    <parent link="panda_link6"/>
    <child link="panda_link7"/>
    <origin xyz="0.088 0 0" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.8973" upper="2.8973" effort="12.0" velocity="2.61"/>
  </joint>
  <!-- DH flange row: d=0.107 (fixed) -->
  <joint name="panda_joint8" type="fixed">
    <parent link="panda_link7"/>
    <child link="panda_link8"/>
    <origin xyz="0 0 0.107" rpy="0 0 0"/>
  </joint>
  <!-- hand = flange * RotZ(-pi/4) (Franka product manual, Hand mechanical data) -->
  <joint name="panda_hand_joint" type="fixed">
    <parent link="panda_link8"/>
    <child link="panda_hand"/>
    <origin xyz="0 0 0" rpy="0 0 -0.7853981633974483"/>
  </joint>
  <!-- finger joint locked closed (0 m): hand z = +0.0584; fixed so the arm stays 7-DoF -->
  <joint name="panda_finger_joint1" type="fixed">
    <parent link="panda_hand"/>
    <child link="panda_leftfinger"/>
    <origin xyz="0 0 0.0584" rpy="0 0 0"/>
  </joint>
  <!-- finger joint locked closed (0 m): hand z = +0.0584, turned by pi about z (inertia is symmetric) -->
  <joint name="panda_finger_joint2" type="fixed">
    <parent link="panda_hand"/>
    <child link="panda_rightfinger"/>
    <origin xyz="0 0 0.0584" rpy="0 0 3.141592653589793"/>
  </joint>
  <!-- TCP = hand * TransZ(0.1034), centre of the closed fingertips -->
  <joint name="panda_tcp_joint" type="fixed">
    <parent link="panda_hand"/>
    <child link="panda_tcp"/>
    <origin xyz="0 0 0.1034" rpy="0 0 0"/>
  </joint>
</robot>
