<!-- The arm-held pole of Schaal (1997), "Learning From Demonstration", §2.3, Figs 5-6: a 7-DoF
     anthropomorphic arm balancing a pole on its fingertip, watched by two cameras.
     Units: SI. The task's command is the fingertip's horizontal acceleration (m/s^2); the
     task's servo turns it into the seven joint torques of the actuators below. Constants and
     sources: lab/domains/arm_pole/constants.py and README.md; scene.xml adds floor and light. -->
<mujoco model="arm_pole">
  <include file="../common/visual.xml"/>
  <compiler angle="radian" autolimits="true"/>
  <!-- 600 Hz physics (10 substeps per 60 Hz control step; the servo runs at each). No contacts:
       geoms are visual (class visual), the pole stands on its joint. -->
  <option timestep="0.00166666666666667" integrator="implicitfast" gravity="0 0 -9.81">
    <flag contact="disable"/>
  </option>

  <asset>
    <material name="arm" rgba="0.55 0.57 0.6 1"/>
    <material name="joint" rgba="0.3 0.32 0.35 1"/>
    <material name="pole_white" rgba="0.92 0.92 0.88 1"/>
    <material name="blob_low" rgba="0.1 0.85 0.1 1" emission="0.6"/>
    <material name="blob_high" rgba="0.85 0.1 0.85 1" emission="0.6"/>
    <material name="stand" rgba="0.25 0.25 0.28 1"/>
  </asset>

  <default>
    <default class="arm_joint">
      <joint type="hinge" damping="0.1" armature="0.05"/>
    </default>
  </default>

  <worldbody>
    <geom name="pedestal" class="visual" type="cylinder" fromto="0 0 0 0 0 1.22" size="0.08" material="stand"/>
    <geom name="torso" class="visual" type="box" pos="-0.05 0.18 1.3" size="0.1 0.16 0.12" material="stand"/>
    <!-- The stereo head: 1.6 m in front of the workspace, facing the arm, 1.2 m baseline; both
         cameras look at (0.45, 0, 1.95). 640x480, fovy 50 degrees. -->
    <camera name="left_eye" pos="2.05 -0.6 2.0" mode="targetbody" target="gaze" fovy="50"/>
    <camera name="right_eye" pos="2.05 0.6 2.0" mode="targetbody" target="gaze" fovy="50"/>
    <camera name="side" pos="0.4 -3.0 1.9" xyaxes="1 0 0 0 0.15 1" fovy="45"/>
    <camera name="outside" pos="2.2 -1.9 2.1" mode="targetbody" target="gaze" fovy="45"/>
    <body name="gaze" pos="0.45 0 1.95"/>
    <geom name="head" class="visual" type="box" pos="2.1 0 2.0" size="0.04 0.65 0.03" material="stand"/>

    <body name="shoulder" pos="0 0 1.3">
      <joint name="shoulder_flexion" class="arm_joint" axis="0 1 0" range="-3.1 1.0"/>
      <joint name="shoulder_abduction" class="arm_joint" axis="1 0 0" range="-1.6 1.6"/>
      <joint name="humeral_rotation" class="arm_joint" axis="0 0 1" range="-1.8 1.8"/>
      <inertial pos="0 0 -0.15" mass="3.5" diaginertia="0.0285 0.0285 0.004"/>
      <geom name="shoulder_ball" class="visual" type="sphere" size="0.06" material="joint"/>
      <geom name="upper_arm" class="visual" type="capsule" fromto="0 0 0 0 0 -0.3" size="0.045" material="arm"/>
      <body name="forearm" pos="0 0 -0.3">
        <joint name="elbow" class="arm_joint" axis="0 1 0" range="-2.6 0.0"/>
        <inertial pos="0 0 -0.15" mass="2.2" diaginertia="0.0175 0.0175 0.002"/>
        <geom name="elbow_ball" class="visual" type="sphere" size="0.05" material="joint"/>
        <geom name="forearm" class="visual" type="capsule" fromto="0 0 0 0 0 -0.3" size="0.035" material="arm"/>
        <body name="hand" pos="0 0 -0.3">
          <joint name="wrist_rotation" class="arm_joint" axis="0 0 1" range="-2.0 2.0"/>
          <joint name="wrist_flexion" class="arm_joint" axis="0 1 0" range="-2.0 2.0"/>
          <joint name="wrist_abduction" class="arm_joint" axis="1 0 0" range="-1.2 1.2"/>
          <inertial pos="0 0 -0.06" mass="0.6" diaginertia="0.001 0.001 0.0004"/>
          <geom name="wrist_ball" class="visual" type="sphere" size="0.035" material="joint"/>
          <geom name="palm" class="visual" type="box" pos="0 0 -0.05" size="0.025 0.04 0.05" material="arm"/>
          <geom name="finger" class="visual" type="capsule" fromto="0 0 -0.1 0 0 -0.12" size="0.01" material="arm"/>
          <site name="fingertip" pos="0 0 -0.12" size="0.012" rgba="0.2 0.2 0.2 1"/>
          <!-- The pole stands on the fingertip. Its frame is the world's at the home posture
               (this quat undoes the hand's home orientation, a half turn about y). -->
          <body name="pole" pos="0 0 -0.12" quat="0 0 1 0">
            <joint name="pole_tilt_x" type="hinge" axis="0 1 0" damping="0.002" range="-1.4 1.4"/>
            <joint name="pole_tilt_y" type="hinge" axis="-1 0 0" damping="0.002" range="-1.4 1.4"/>
            <!-- Uniform rod of length 1 m, 0.2 kg (the task resizes it: lab.domains.arm_pole.tasks). -->
            <inertial pos="0 0 0.5" mass="0.2" diaginertia="0.016674 0.016674 1.44e-05"/>
            <geom name="pole" class="visual" type="capsule" fromto="0 0 0 0 0 1" size="0.012" material="pole_white"/>
            <geom name="blob_low" class="visual" type="sphere" pos="0 0 0.35" size="0.03" material="blob_low"/>
            <geom name="blob_high" class="visual" type="sphere" pos="0 0 0.95" size="0.03" material="blob_high"/>
            <site name="blob_low" pos="0 0 0.35" size="0.005"/>
            <site name="blob_high" pos="0 0 0.95" size="0.005"/>
            <site name="pole_top" pos="0 0 1" size="0.005"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <!-- Joint torques through a 10 ms first-order lag (hydraulic valves), limited per joint (N m). -->
  <actuator>
    <general name="shoulder_flexion" joint="shoulder_flexion" ctrlrange="-45 45" dyntype="filter" dynprm="0.01" gainprm="1" biastype="none"/>
    <general name="shoulder_abduction" joint="shoulder_abduction" ctrlrange="-45 45" dyntype="filter" dynprm="0.01" gainprm="1" biastype="none"/>
    <general name="humeral_rotation" joint="humeral_rotation" ctrlrange="-20 20" dyntype="filter" dynprm="0.01" gainprm="1" biastype="none"/>
    <general name="elbow" joint="elbow" ctrlrange="-30 30" dyntype="filter" dynprm="0.01" gainprm="1" biastype="none"/>
    <general name="wrist_rotation" joint="wrist_rotation" ctrlrange="-6 6" dyntype="filter" dynprm="0.01" gainprm="1" biastype="none"/>
    <general name="wrist_flexion" joint="wrist_flexion" ctrlrange="-6 6" dyntype="filter" dynprm="0.01" gainprm="1" biastype="none"/>
    <general name="wrist_abduction" joint="wrist_abduction" ctrlrange="-6 6" dyntype="filter" dynprm="0.01" gainprm="1" biastype="none"/>
  </actuator>

  <sensor>
    <framepos name="fingertip_position" objtype="site" objname="fingertip"/>
    <framepos name="blob_low_position" objtype="site" objname="blob_low"/>
    <framepos name="blob_high_position" objtype="site" objname="blob_high"/>
  </sensor>

  <keyframe>
    <key name="home" qpos="-0.804767 0 0 -1.443228 0 -0.893597 0 0 0"/>
  </keyframe>
</mujoco>
