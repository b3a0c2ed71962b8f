<!-- Torque-limited pendulum of Doya (2000) used by Schaal (1997) for the swing-up, Fig. 1a.
     m l^2 theta_ddot = -mu theta_dot + m g l sin(theta) + u, with m = l = 1, g = 9.81,
     mu = 0.01, |u| <= 5 < m g l (so the pendulum must be pumped). theta = 0 upright.
     Units: SI. See README.md for sources; scene.xml adds floor, light and sky. -->
<mujoco model="pendulum">
  <include file="../common/visual.xml"/>
  <compiler angle="radian" autolimits="true"/>
  <!-- No collision detection: every geom is visual (contype = conaffinity = 0), so no contact
       can arise and the collision pass would only cost time (a third of each physics step). -->
  <option timestep="0.00166666666666667" integrator="implicitfast" gravity="0 0 -9.81">
    <flag contact="disable"/>
  </option>

  <worldbody>
    <geom name="post" class="visual" type="cylinder" fromto="0 0.05 0 0 0.05 1.2" size="0.03" material="rail"/>
    <camera name="front" pos="0 -4.2 1.2" xyaxes="1 0 0 0 0 1" fovy="45"/>

    <body name="pole" pos="0 0 1.2">
      <!-- Viscous friction mu = 0.01 N m s/rad. -->
      <joint name="hinge" type="hinge" axis="0 1 0" damping="0.01"/>
      <!-- Point mass m = 1 kg at l = 1 m (a tiny inertia keeps MuJoCo's body valid; it adds
           1e-6 kg m^2 to m l^2 = 1). -->
      <inertial pos="0 0 1" mass="1" diaginertia="1e-6 1e-6 1e-6"/>
      <geom name="rod" class="visual" type="capsule" fromto="0 0 0 0 0 1" size="0.02" material="pole"/>
      <geom name="bob" class="visual" type="sphere" pos="0 0 1" size="0.08" material="body"/>
      <site name="tip" pos="0 0 1" size="0.02"/>
    </body>
  </worldbody>

  <actuator>
    <motor name="torque" joint="hinge" gear="1" ctrlrange="-5 5"/>
  </actuator>

  <sensor>
    <jointpos name="angle" joint="hinge"/>
    <jointvel name="angular_velocity" joint="hinge"/>
  </sensor>

  <keyframe>
    <!-- Hanging at rest: the swing-up's starting state. -->
    <key name="home" qpos="3.14159265358979" qvel="0"/>
  </keyframe>
</mujoco>
