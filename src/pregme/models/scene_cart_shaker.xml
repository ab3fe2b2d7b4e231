<mujoco model="scene_cart_shaker_paper">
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
    <body name="cart" pos="0.7 -0.3 0.25">
      <joint name="cart_x" type="slide" axis="1 0 0" frictionloss="1.43226" damping="0.5" />
      <joint name="cart_y" type="slide" axis="0 1 0" frictionloss="1.43226" damping="0.5" />
      <joint name="cart_z" type="slide" axis="0 0 1" />
      <joint name="cart_yaw" type="hinge" axis="0 0 1" frictionloss="0.3" />
      <inertial pos="0 0 0" mass="13.4" diaginertia="0.4466666666666667 0.22333333333333338 0.5806666666666668" />
      <geom type="box" size="0.2 0.3 0.1" rgba="0.5 0.3 0.1 1" contype="4" conaffinity="1" />
      <geom type="sphere" size="0.05" pos="-0.15000000000000002 -0.25 -0.2" condim="1" priority="1" rgba="0.1 0.1 0.1 1" contype="4" conaffinity="1" />
      <geom type="sphere" size="0.05" pos="-0.15000000000000002 0.25 -0.2" condim="1" priority="1" rgba="0.1 0.1 0.1 1" contype="4" conaffinity="1" />
      <geom type="sphere" size="0.05" pos="0.15000000000000002 -0.25 -0.2" condim="1" priority="1" rgba="0.1 0.1 0.1 1" contype="4" conaffinity="1" />
      <geom type="sphere" size="0.05" pos="0.15000000000000002 0.25 -0.2" condim="1" priority="1" rgba="0.1 0.1 0.1 1" contype="4" conaffinity="1" />
      <body name="cart_handle" pos="0.0 0.3 0.0">
        <inertial pos="0.0 0.0 0.275" mass="1.2" diaginertia="0.030250000000000003 0.030250000000000003 0.0001" />
        <geom type="capsule" fromto="0.0 0.0 0.0 0.0 0.0 0.55" size="0.015" rgba="0.3 0.3 0.3 1" contype="4" conaffinity="1" />
        <site name="cart_grasp" pos="0.0 0.0 0.55" size="0.01" />
      </body>
    </body>
  </worldbody>
  <equality>
    <weld name="hold_base" body1="base" active="false" solref="0.004 1" />
    <weld name="grasp_shaker" body1="gripper" body2="shaker" active="false" solref="0.004 1" />
    <connect name="grasp_cart" body1="gripper" body2="cart_handle" anchor="0.0 0.0 0.09" active="false" solref="0.004 1" />
  </equality>
</mujoco>
