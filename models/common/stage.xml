<!-- The stage every scene shares: a gradient skybox and the floor's checker material. Included
     by each model's scene.xml, which places its own floor and light. -->
<mujoco>
  <asset>
    <texture name="skybox" type="skybox" builtin="gradient" rgb1="0.45 0.6 0.75" rgb2="0.1 0.15 0.2"
             width="256" height="256"/>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.2 0.3 0.4" rgb2="0.15 0.2 0.3"
             width="256" height="256" mark="edge" markrgb="0.3 0.4 0.5"/>
    <material name="grid" texture="grid" texrepeat="4 4" texuniform="true" reflectance="0"/>
  </asset>
</mujoco>
