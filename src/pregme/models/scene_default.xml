<mujoco model="scene_default_paper">
  <include file="aerial_manipulator_paper.xml" />
  <visual>
    <global offwidth="1280" offheight="720" />
  </visual>
  <worldbody>
    <light pos="0 0 6" dir="0 0 -1" directional="true" />
    <geom name="floor" type="plane" size="10.0 10.0 0.1" rgba="0.6 0.65 0.6 1" contype="1" conaffinity="1" />
  </worldbody>
  <equality>
    <weld name="hold_base" body1="base" active="false" solref="0.004 1" />
  </equality>
</mujoco>
