<mujoco model="scene_default_staff_paper">
  <include file="aerial_manipulator_paper.xml" />
  <visual>
    <global offwidth="1280" offheight="720" />
  </visual>
  <worldbody>
    <light pos="0 0 6" dir="0 0 -1" directional="true" />
    <geom name="floor" type="plane" size="10.0 10.0 0.1" rgba="0.6 0.65 0.6 1" contype="1" conaffinity="1" />
    <body name="staff" pos="0 0 0.5">
      <freejoint name="staff_free" />
      <geom type="capsule" size="0.012 0.35" rgba="0.55 0.35 0.15 1" contype="4" conaffinity="1" />
      <inertial pos="0 0 0" mass="0.15" diaginertia="0.0061303999999999985 0.0061303999999999985 1.08e-05" />
      <site name="staff_grasp" pos="0.0 0.0 0.0" quat="0.7071067811865462 0.7071067811865488 0.0 0.0" size="0.006" />
    </body>
  </worldbody>
  <equality>
    <weld name="hold_base" body1="base" active="false" solref="0.004 1" />
    <weld name="grasp_staff" body1="gripper" body2="staff" active="false" solref="0.004 1" />
  </equality>
</mujoco>
