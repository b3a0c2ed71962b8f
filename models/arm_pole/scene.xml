<!-- Schaal's arm-held pole (001 §2.3) on the lab's stage: the model, then the floor and light.
     This is the file the lab loads (`lab.sim.load_model("arm_pole")`). -->
<mujoco model="arm_pole scene">
  <include file="arm_pole.xml"/>
  <include file="../common/stage.xml"/>

  <worldbody>
    <light name="key" pos="1.5 -1 3.5" dir="-0.3 0.2 -1" diffuse="0.6 0.6 0.6"/>
    <geom name="floor" class="visual" type="plane" size="4 4 0.05" material="grid"/>
  </worldbody>
</mujoco>
