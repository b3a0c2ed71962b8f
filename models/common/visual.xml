<!-- The shared look of the lab's models: off-screen buffer, headlight, materials and the
     `visual` default class. Included by each model file; carries no physics. -->
<mujoco>
  <visual>
    <!-- Large enough for 1280x720 off-screen frames; shadows cost most under software GL. -->
    <global offwidth="1280" offheight="720"/>
    <quality shadowsize="0"/>
    <headlight ambient="0.4 0.4 0.4" diffuse="0.6 0.6 0.6" specular="0.1 0.1 0.1"/>
  </visual>

  <asset>
    <material name="rail" rgba="0.5 0.5 0.55 1"/>
    <material name="body" rgba="0.2 0.45 0.8 1"/>
    <material name="pole" rgba="0.9 0.55 0.15 1"/>
    <material name="mark" rgba="0.85 0.15 0.15 1"/>
  </asset>

  <default>
    <!-- Geoms of the lab's models are for looking at: they never collide and carry no mass
         (masses are given by explicit <inertial> elements, from the papers' numbers). -->
    <default class="visual">
      <geom contype="0" conaffinity="0" group="1" density="0"/>
    </default>
  </default>
</mujoco>
