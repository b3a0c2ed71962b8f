<!-- Cart-pole of Schaal (1997), "Learning From Demonstration", Fig. 1b.
     l = 0.75 m (pivot to the pole's centre of mass), m = 0.15 kg, m_c = 1.0 kg.
     Units: SI. State (x, x_dot, theta, theta_dot); theta = 0 upright, positive tilts the tip
     toward +x. Command: horizontal force F on the cart (N). See README.md for sources; scene.xml adds floor, light and sky. -->
<mujoco model="cartpole">
  <include file="../common/visual.xml"/>
  <compiler angle="radian" autolimits="true"/>
  <!-- 600 Hz physics: 60 Hz control (the paper) is 10 substeps. implicitfast is MuJoCo's
       recommended integrator and, unlike RK4, has analytic/FD derivatives (mjd_transitionFD). -->
  <!-- No collision detection: every geom is visual (contype = conaffinity = 0), so no contact
       can arise and the collision pass would only cost time. The slider's range is a joint
       limit, a constraint of its own: it still acts. -->
  <option timestep="0.00166666666666667" integrator="implicitfast" gravity="0 0 -9.81">
    <flag contact="disable"/>
  </option>

  <worldbody>
    <geom name="rail" class="visual" type="box" size="2.6 0.02 0.02" pos="0 0 -0.06" material="rail"/>
    <geom name="stop_left" class="visual" type="box" size="0.02 0.06 0.08" pos="-2.6 0 -0.02" material="mark"/>
    <geom name="stop_right" class="visual" type="box" size="0.02 0.06 0.08" pos="2.6 0 -0.02" material="mark"/>
    <camera name="side" pos="0 -5.5 1.4" xyaxes="1 0 0 0 0.2 1" fovy="45"/>

    <body name="cart">
      <!-- Rails end at +-2.5 m; the task fails earlier (at +-2.4 m, the env's config). -->
      <joint name="slider" type="slide" axis="1 0 0" range="-2.5 2.5"/>
      <inertial pos="0 0 0" mass="1.0" diaginertia="0.01 0.01 0.01"/>
      <geom name="cart" class="visual" type="box" size="0.2 0.1 0.05" material="body"/>
      <camera name="track" mode="trackcom" pos="0 -3.5 0.75" xyaxes="1 0 0 0 0 1" fovy="45"/>

      <body name="pole">
        <joint name="hinge" type="hinge" axis="0 1 0"/>
        <!-- Uniform rod of length 2l = 1.5 m: COM at l, inertia m (2l)^2 / 12 about the COM. -->
        <inertial pos="0 0 0.75" mass="0.15" diaginertia="0.028125 0.028125 1e-6"/>
        <geom name="pole" class="visual" type="capsule" fromto="0 0 0 0 0 1.5" size="0.02" material="pole"/>
        <site name="pole_tip" pos="0 0 1.5" size="0.03" rgba="0.85 0.15 0.15 1"/>
      </body>
    </body>
  </worldbody>

  <actuator>
    <motor name="force" joint="slider" gear="1" ctrlrange="-50 50"/>
  </actuator>

  <sensor>
    <jointpos name="cart_position" joint="slider"/>
    <jointvel name="cart_velocity" joint="slider"/>
    <jointpos name="pole_angle" joint="hinge"/>
    <jointvel name="pole_angular_velocity" joint="hinge"/>
    <framepos name="pole_tip_position" objtype="site" objname="pole_tip"/>
  </sensor>

  <keyframe>
    <key name="home" qpos="0 0" qvel="0 0"/>
  </keyframe>
</mujoco>
