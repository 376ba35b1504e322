<?xml version="1.0"?>
<!-- Planar 4RRR RA-PKM of robots/4rrr.yaml as a URDF spanning tree: leg 1 carries the
     platform (its third revolute), legs 2-4 are cut at the platform revolutes (3d closures in
     robots/4rrr.loops.yml). Zero configuration: every crank and distal link along the base x axis.
     Source: illustrative (written for mrpgen: no public URDF of a redundantly actuated parallel
     robot was found; same licence as this repository). -->
<robot name="fourrrr">
  <link name="base"/>
  <link name="crank1"/>
  <link name="distal1"/>
  <joint name="A1" type="revolute">
    <parent link="base"/>
    <child link="crank1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.3" upper="6.3" effort="1" velocity="1"/>
  </joint>
  <joint name="elbow1" type="revolute">
    <parent link="crank1"/>
    <child link="distal1"/>
    <origin xyz="0.3 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.3" upper="6.3" effort="1" velocity="1"/>
  </joint>
  <link name="crank2"/>
  <link name="distal2"/>
  <joint name="A2" type="revolute">
    <parent link="base"/>
    <child link="crank2"/>
    <origin xyz="0.6 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.3" upper="6.3" effort="1" velocity="1"/>
  </joint>
  <joint name="elbow2" type="revolute">
    <parent link="crank2"/>
    <child link="distal2"/>
    <origin xyz="0.3 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.3" upper="6.3" effort="1" velocity="1"/>
  </joint>
  <link name="tip2"/>
  <joint name="tip2_fix" type="fixed">
    <parent link="distal2"/>
    <child link="tip2"/>
    <origin xyz="0.3 0 0" rpy="0 0 0"/>
  </joint>
  <link name="crank3"/>
  <link name="distal3"/>
  <joint name="A3" type="revolute">
    <parent link="base"/>
    <child link="crank3"/>
    <origin xyz="0.6 0.6 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.3" upper="6.3" effort="1" velocity="1"/>
  </joint>
  <joint name="elbow3" type="revolute">
    <parent link="crank3"/>
    <child link="distal3"/>
    <origin xyz="0.3 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.3" upper="6.3" effort="1" velocity="1"/>
  </joint>
  <link name="tip3"/>
  <joint name="tip3_fix" type="fixed">
    <parent link="distal3"/>
    <child link="tip3"/>
    <origin xyz="0.3 0 0" rpy="0 0 0"/>
  </joint>
  <link name="crank4"/>
  <link name="distal4"/>
  <joint name="A4" type="revolute">
    <parent link="base"/>
    <child link="crank4"/>
    <origin xyz="0 0.6 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.3" upper="6.3" effort="1" velocity="1"/>
  </joint>
  <joint name="elbow4" type="revolute">
    <parent link="crank4"/>
    <child link="distal4"/>
    <origin xyz="0.3 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.3" upper="6.3" effort="1" velocity="1"/>
  </joint>
  <link name="tip4"/>
  <joint name="tip4_fix" type="fixed">
    <parent link="distal4"/>
    <child link="tip4"/>
    <origin xyz="0.3 0 0" rpy="0 0 0"/>
  </joint>
  <link name="platform"/>
  <joint name="B1" type="revolute">
    <parent link="distal1"/>
    <child link="platform"/>
    <origin xyz="0.3 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.3" upper="6.3" effort="1" velocity="1"/>
  </joint>
  <link name="centre"/>
  <joint name="centre_fix" type="fixed">
    <parent link="platform"/>
    <child link="centre"/>
    <origin xyz="0.07071067811865475 0.07071067811865475 0" rpy="0 0 0"/>
  </joint>
  <link name="B2_frame"/>
  <joint name="B2_fix" type="fixed">
    <parent link="platform"/>
    <child link="B2_frame"/>
    <origin xyz="0.1414213562373095 0 0" rpy="0 0 0"/>
  </joint>
  <link name="B3_frame"/>
  <joint name="B3_fix" type="fixed">
    <parent link="platform"/>
    <child link="B3_frame"/>
    <origin xyz="0.1414213562373095 0.1414213562373095 0" rpy="0 0 0"/>
  </joint>
  <link name="B4_frame"/>
  <joint name="B4_fix" type="fixed">
    <parent link="platform"/>
    <child link="B4_frame"/>
    <origin xyz="0 0.1414213562373095 0" rpy="0 0 0"/>
  </joint>
</robot>
