<!-- A light 4-DOF servo arm (yaw, shoulder, elbow and wrist pitch) for the quad_plus_arm4 vehicle.
     Written for pregme (examples/vehicles/README.md gives the source or "E" of every number).
     Frames: z along the arm (the vehicle file mounts it hanging, z down); the root body is the
     base plate, each other body one link on one hinge at its origin; the "grasp" site on the wrist
     link is where a grasped object is held. Inertias: solid cylinders/boxes of each link's size. -->
<mujoco model="arm4">
  <compiler angle="radian"/>
  <worldbody>
    <body name="arm4_base">
      <inertial pos="0 0 0.02" mass="0.06" diaginertia="2.0e-5 2.0e-5 2.4e-5"/>
      <geom type="cylinder" fromto="0 0 0 0 0 0.04" size="0.022"/>
      <body name="turret" pos="0 0 0.04">
        <joint name="yaw" type="hinge" axis="0 0 1" range="-3.14 3.14" limited="true"/>
        <inertial pos="0 0 0.015" mass="0.06" diaginertia="1.4e-5 1.6e-5 1.2e-5"/>
        <geom type="capsule" fromto="0 0 0 0 0 0.03" size="0.018"/>
        <body name="upper_arm" pos="0 0 0.03">
          <joint name="shoulder_pitch" type="hinge" axis="0 1 0" range="-1.2 1.2" limited="true"/>
          <inertial pos="0 0 0.07" mass="0.065" diaginertia="8.0e-5 8.0e-5 9.0e-6"/>
          <geom type="capsule" fromto="0 0 0 0 0 0.11" size="0.016"/>
          <body name="forearm" pos="0 0 0.11">
            <joint name="elbow_pitch" type="hinge" axis="0 1 0" range="-1.5 1.5" limited="true"/>
            <inertial pos="0 0 0.055" mass="0.055" diaginertia="5.2e-5 5.2e-5 6.0e-6"/>
            <geom type="capsule" fromto="0 0 0 0 0 0.10" size="0.014"/>
            <body name="wrist" pos="0 0 0.10">
              <joint name="wrist_pitch" type="hinge" axis="0 1 0" range="-1.6 1.6" limited="true"/>
              <inertial pos="0 0 0.035" mass="0.06" diaginertia="2.6e-5 2.4e-5 1.1e-5"/>
              <geom type="box" pos="0 0 0.035" size="0.02 0.0125 0.035"/>
              <site name="grasp" pos="0 0 0.07"/>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>
