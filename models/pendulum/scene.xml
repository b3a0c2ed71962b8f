<!-- Doya's torque-limited pendulum (001, Fig. 1a) on the lab's stage: the model, then the floor, light and skybox. This is the
     file the lab loads (`lab.sim.load_model("pendulum")`); pendulum.xml alone is the bare model. -->
<mujoco model="pendulum scene">
  <include file="pendulum.xml"/>
  <include file="../common/stage.xml"/>

  <worldbody>
    <light name="key" pos="0 -2 4" dir="0 0.4 -1" diffuse="0.6 0.6 0.6"/>
    <geom name="floor" class="visual" type="plane" size="10 10 0.05" pos="0 0 0" material="grid"/>
  </worldbody>
</mujoco>
