<mujoco model="scene_default_shaker_paper">
  <include file="aerial_manipulator_paper.xml" />
  <visual>
    <global offwidth="1280" offheight="720" />
  </visual>
  <worldbody>
    <light pos="0 0 6" dir="0 0 -1" directional="true" />
    <geom name="floor" type="plane" size="10.0 10.0 0.1" rgba="0.6 0.65 0.6 1" contype="1" conaffinity="1" />
    <body name="shaker" pos="0 0 0.5">
      <freejoint name="shaker_free" />
      <geom type="cylinder" size="0.042 0.1" rgba="0.75 0.75 0.8 1" contype="4" conaffinity="1" />
      <inertial pos="0 0 0" mass="0.22" diaginertia="0.0009273733333333335 0.0009273733333333335 0.00038808" />
      <site name="shaker_grasp" pos="0.0 0.0 0.08" quat="1.6155445744325867e-15 1.0 0.0 0.0" size="0.006" />
    </body>
  </worldbody>
  <equality>
    <weld name="hold_base" body1="base" active="false" solref="0.004 1" />
    <weld name="grasp_shaker" body1="gripper" body2="shaker" active="false" solref="0.004 1" />
  </equality>
</mujoco>
