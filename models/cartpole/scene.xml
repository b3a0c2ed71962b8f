<!-- Schaal's cart-pole (001, Fig. 1b) on the lab's stage: the model, then the floor, light and skybox. This is the
     file the lab loads (`lab.sim.load_model("cartpole")`); cartpole.xml alone is the bare model. -->
<mujoco model="cartpole scene">
  <include file="cartpole.xml"/>
  <include file="../common/stage.xml"/>

  <worldbody>
    <light name="key" pos="0 -2 4" dir="0 0.4 -1" diffuse="0.6 0.6 0.6"/>
    <geom name="floor" class="visual" type="plane" size="10 10 0.05" pos="0 0 -0.12" material="grid"/>
  </worldbody>
</mujoco>
