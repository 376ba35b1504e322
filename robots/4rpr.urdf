<?xml version="1.0"?>
<!-- Planar 4RPR RA-PKM of robots/4rpr.yaml as a URDF spanning tree: leg 1 carries the
     platform, legs 2-4 are cut at the platform revolutes (3d closures in robots/4rpr.loops.yml).
     Zero configuration: every prismatic joint at 0 (zero leg length), every revolute at 0.
     Source: illustrative (written for mrpgen; same licence as this repository). -->
<robot name="fourrpr">
  <link name="base"/>
  <link name="leg1_arm"/>
  <link name="leg1_slider"/>
  <joint name="A1" type="revolute">
    <parent link="base"/>
    <child link="leg1_arm"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.3" upper="6.3" effort="1" velocity="1"/>
  </joint>
  <joint name="leg1_P" type="prismatic">
    <parent link="leg1_arm"/>
    <child link="leg1_slider"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="0" upper="0.8" effort="1" velocity="1"/>
  </joint>
  <link name="leg2_arm"/>
  <link name="leg2_slider"/>
  <joint name="A2" type="revolute">
    <parent link="base"/>
    <child link="leg2_arm"/>
    <origin xyz="0.5 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.3" upper="6.3" effort="1" velocity="1"/>
  </joint>
  <joint name="leg2_P" type="prismatic">
    <parent link="leg2_arm"/>
    <child link="leg2_slider"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="0" upper="0.8" effort="1" velocity="1"/>
  </joint>
  <link name="leg3_arm"/>
  <link name="leg3_slider"/>
  <joint name="A3" type="revolute">
    <parent link="base"/>
    <child link="leg3_arm"/>
    <origin xyz="0.5 0.5 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.3" upper="6.3" effort="1" velocity="1"/>
  </joint>
  <joint name="leg3_P" type="prismatic">
    <parent link="leg3_arm"/>
    <child link="leg3_slider"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="0" upper="0.8" effort="1" velocity="1"/>
  </joint>
  <link name="leg4_arm"/>
  <link name="leg4_slider"/>
  <joint name="A4" type="revolute">
    <parent link="base"/>
    <child link="leg4_arm"/>
    <origin xyz="0 0.5 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.3" upper="6.3" effort="1" velocity="1"/>
  </joint>
  <joint name="leg4_P" type="prismatic">
    <parent link="leg4_arm"/>
    <child link="leg4_slider"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="0" upper="0.8" effort="1" velocity="1"/>
  </joint>
  <link name="platform"/>
  <joint name="leg1_C" type="revolute">
    <parent link="leg1_slider"/>
    <child link="platform"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.3" upper="6.3" effort="1" velocity="1"/>
  </joint>
  <link name="C"/>
  <joint name="C_fix" type="fixed">
    <parent link="platform"/>
    <child link="C"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
  <link name="B"/>
  <joint name="B_fix" type="fixed">
    <parent link="platform"/>
    <child link="B"/>
    <origin xyz="0.15 0 0" rpy="0 0 0"/>
  </joint>
  <link name="D"/>
  <joint name="D_fix" type="fixed">
    <parent link="platform"/>
    <child link="D"/>
    <origin xyz="0.075 0.12990381056766578 0" rpy="0 0 0"/>
  </joint>
</robot>
