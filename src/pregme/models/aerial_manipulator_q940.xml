<mujoco model="aerial_manipulator_q940">
  <compiler angle="radian" autolimits="true" />
  <option timestep="0.001" integrator="Euler" gravity="0.0 0.0 -9.81">
    <flag eulerdamp="disable" />
  </option>
  <worldbody>
    <body name="base" pos="0 0 1.5">
      <freejoint name="base_free" />
      <inertial pos="0 0 0" mass="5.212259" fullinertia="0.19780247302562767 0.1906707985273081 0.33504599719254813 -0.0004267874803905221 -0.00042550570819234354 0.000170943754259805" />
      <geom name="base_link" type="box" size="0.334345 0.341425 0.12845" pos="-0.00035967755247772674 -0.0010507947513736366 0.010200290225600858" quat="1.0 0.0 0.0 0.0" rgba="0.25 0.25 0.3 1" contype="2" conaffinity="1" />
      <geom name="battery" type="box" size="0.03575 0.0955 0.026" pos="-0.019609677552477726 -0.0005507947513736366 -0.05424870977439915" quat="1.0 0.0 0.0 0.0" rgba="0.25 0.25 0.3 1" contype="2" conaffinity="1" />
      <geom name="flight_board" type="box" size="0.042655 0.022135 0.00514" pos="-0.00035967755247772674 -0.0010507947513736366 -0.08224870977439915" quat="1.0 0.0 0.0 0.0" rgba="0.25 0.25 0.3 1" contype="2" conaffinity="1" />
      <geom name="rotor1" type="box" size="0.086905 0.086905 0.0025" pos="0.2522003224475223 -0.25399079475137365 0.05024129022560085" quat="1.0 0.0 0.0 0.0" rgba="0.25 0.25 0.3 1" contype="2" conaffinity="1" />
      <geom name="rotor2" type="box" size="0.086905 0.086905 0.0025" pos="-0.2532196775524777 0.25159920524862633 0.05024129022560085" quat="1.0 0.0 0.0 0.0" rgba="0.25 0.25 0.3 1" contype="2" conaffinity="1" />
      <geom name="rotor3" type="box" size="0.086905 0.086905 0.0025" pos="0.2523203224475223 0.25177920524862635 0.05024129022560085" quat="1.0 0.0 0.0 0.0" rgba="0.25 0.25 0.3 1" contype="2" conaffinity="1" />
      <geom name="rotor4" type="box" size="0.086905 0.086905 0.0025" pos="-0.2532296775524777 -0.2536907947513736 0.05024129022560085" quat="1.0 0.0 0.0 0.0" rgba="0.25 0.25 0.3 1" contype="2" conaffinity="1" />
      <geom name="camera_front_low" type="box" size="0.00875 0.0455 0.014" pos="0.09964032244752227 0.026949205248626363 -0.022248709774399147" quat="1.0 0.0 0.0 0.0" rgba="0.25 0.25 0.3 1" contype="2" conaffinity="1" />
      <geom name="camera_front_high" type="box" size="0.00875 0.0455 0.014" pos="0.09964032244752227 0.026949205248626363 0.01575129022560086" quat="1.0 0.0 0.0 0.0" rgba="0.25 0.25 0.3 1" contype="2" conaffinity="1" />
      <geom name="camera_down" type="box" size="0.00875 0.0455 0.014" pos="0.054640322447522274 0.026949205248626363 -0.08224870977439915" quat="1.0 0.0 0.0 0.0" rgba="0.25 0.25 0.3 1" contype="2" conaffinity="1" />
      <site name="rotor1" pos="0.2522003224475223 -0.25399079475137365 0.05024129022560085" type="cylinder" size="0.2286 0.004" rgba="0.8 0.2 0.2 0.3" />
      <site name="rotor2" pos="-0.2532196775524777 0.25159920524862633 0.05024129022560085" type="cylinder" size="0.2286 0.004" rgba="0.8 0.2 0.2 0.3" />
      <site name="rotor3" pos="0.2523203224475223 0.25177920524862635 0.05024129022560085" type="cylinder" size="0.2286 0.004" rgba="0.2 0.2 0.8 0.3" />
      <site name="rotor4" pos="-0.2532296775524777 -0.2536907947513736 0.05024129022560085" type="cylinder" size="0.2286 0.004" rgba="0.2 0.2 0.8 0.3" />
      <site name="imu" pos="0 0 0" size="0.01" />
      <body name="arm_base" pos="-0.00035967755247772674 -0.0010507947513736366 -0.08224870977439915" quat="1.1423625238904151e-15 0.7071067811865462 -0.7071067811865488 -1.1423625238904192e-15">
        <inertial pos="0.000202 0.0 0.03962" mass="0.42" fullinertia="0.00032289 0.00032183 0.00019377 0.0 0.0 0.0" />
        <geom type="capsule" fromto="0.0 0.0 0.0 0.0 0.0 0.097" size="0.04" rgba="0.85 0.85 0.9 1" contype="2" conaffinity="1" />
        <body name="link_a" pos="-0.000181 0.0 0.097" quat="1.0 0.0 0.0 0.0">
          <inertial pos="0.029013 3e-06 0.030656" mass="0.54" fullinertia="0.00014682 0.00020934 0.00020415 0.0 -5.421e-05 0.0" />
          <joint name="j1" type="hinge" axis="0.0 0.0 1.0" range="-3.14 3.14" damping="0.5" frictionloss="0.01" armature="0.01" actuatorfrcrange="-180.0 180.0" />
          <geom type="capsule" fromto="0.0 0.0 0.0 0.0762 0.0 0.0397" size="0.035" rgba="0.8 0.82 0.93 1" contype="2" conaffinity="1" />
          <body name="link_b" pos="0.076181 0.0 0.039711" quat="0.49999999999999817 0.5 0.5000000000000018 0.5">
            <inertial pos="2e-06 0.11028 0.006764" mass="0.41" fullinertia="0.0018313 0.00014331 0.0018654 0.0 0.0 0.00013472" />
            <joint name="j2" type="hinge" axis="0.0 0.0 1.0" range="-1.0 1.0" damping="0.5" frictionloss="0.01" armature="0.01" actuatorfrcrange="-200.0 200.0" />
            <geom type="capsule" fromto="0.0 0.0 0.0 0.0 0.2104 0.0" size="0.03" rgba="0.9 0.92 0.93 1" contype="2" conaffinity="1" />
            <body name="link_c" pos="0.0 0.21038 -0.041" quat="1.6155445744325867e-15 -1.0 0.0 0.0">
              <inertial pos="-5e-06 -0.026863 0.027126" mass="0.28" fullinertia="9.5672e-05 6.2054e-05 8.7384e-05 0.0 0.0 2.6805e-05" />
              <joint name="j3" type="hinge" axis="0.0 0.0 1.0" range="-1.2 1.2" damping="0.5" frictionloss="0.01" armature="0.005" actuatorfrcrange="-80.0 80.0" />
              <geom type="capsule" fromto="0.0 0.0 0.0 0.0 -0.0659 0.035" size="0.028" rgba="0.8 0.82 0.93 1" contype="2" conaffinity="1" />
              <body name="link_d" pos="0.0 -0.065909 0.035" quat="0.49999999999999817 0.5 0.5 -0.5000000000000018">
                <inertial pos="0.043748 -1e-06 0.059027" mass="0.4" fullinertia="0.00049775 0.00066058 0.00028236 0.0 -0.0002222 0.0" />
                <joint name="j4" type="hinge" axis="0.0 0.0 1.0" range="-3.14 3.14" damping="0.5" frictionloss="0.01" armature="0.002" actuatorfrcrange="-20.0 20.0" />
                <geom type="capsule" fromto="0.0 0.0 0.0 0.035 0.0 0.124" size="0.025" rgba="0.9 0.92 0.93 1" contype="2" conaffinity="1" />
                <body name="link_e" pos="0.035 0.0 0.124" quat="-3.83026943495679e-15 -0.7071067811865475 -1.27675647831893e-15 0.7071067811865475">
                  <inertial pos="-0.026863 5e-06 0.027126" mass="0.1028" fullinertia="6.2054e-05 9.5672e-05 8.7384e-05 0.0 2.6805e-05 0.0" />
                  <joint name="j5" type="hinge" axis="0.0 0.0 1.0" range="-2.9 2.9" damping="0.5" frictionloss="0.01" armature="0.002" actuatorfrcrange="-10.0 10.0" />
                  <geom type="capsule" fromto="0.0 0.0 0.0 -0.0659 0.0 0.035" size="0.022" rgba="0.8 0.82 0.93 1" contype="2" conaffinity="1" />
                  <body name="link_f" pos="-0.065909 0.0 0.035" quat="1.1423625238904151e-15 0.7071067811865462 1.1423625238904192e-15 -0.7071067811865488">
                    <inertial pos="-7.3e-05 0.0 0.002486" mass="0.17" fullinertia="5.49e-07 5.42e-07 1.053e-06 0.0 0.0 0.0" />
                    <joint name="j6" type="hinge" axis="0.0 0.0 1.0" range="-3.14 3.14" damping="0.5" frictionloss="0.01" armature="0.002" actuatorfrcrange="-20.0 20.0" />
                    <geom type="capsule" fromto="0.0 0.0 0.0 0.0 0.0 0.01" size="0.025" rgba="0.9 0.92 0.93 1" contype="2" conaffinity="1" />
                    <body name="gripper" pos="-0.002 0.0 0.0" quat="1.0 0.0 0.0 0.0">
                      <inertial pos="0.009616857202057603 0.0 0.045444132140572774" mass="0.222006" fullinertia="0.00032441860892722286 0.0003132402755323799 0.000195252106268857 0.0 3.297322212012289e-05 0.0" />
                      <geom name="gripper_base" type="box" size="0.01505 0.022325 0.025005" pos="0.0 0.0 0.025" quat="1.0 0.0 0.0 0.0" rgba="0.15 0.15 0.15 1" contype="2" conaffinity="1" />
                      <geom name="jaw_left" type="box" size="0.03539 0.009205 0.03891" pos="0.0 0.025 0.085" quat="1.0 0.0 0.0 0.0" rgba="0.15 0.15 0.15 1" contype="2" conaffinity="1" />
                      <geom name="jaw_right" type="box" size="0.03539 0.009205 0.03891" pos="0.0 -0.025 0.085" quat="1.0 0.0 0.0 0.0" rgba="0.15 0.15 0.15 1" contype="2" conaffinity="1" />
                      <geom name="camera_gripper" type="box" size="0.00875 0.0455 0.014" pos="0.035 0.0 0.03" quat="1.0 0.0 0.0 0.0" rgba="0.15 0.15 0.15 1" contype="2" conaffinity="1" />
                      <site name="ee" pos="0.0 0.0 0.095" size="0.01" rgba="1 0.5 0 1" />
                      <site name="grasp" pos="0.0 0.0 0.09" size="0.008" rgba="0 1 0 1" />
                    </body>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
  <extension>
    <plugin plugin="mujoco.pid">
      <instance name="pid_j1">
        <config key="kp" value="85.0" />
        <config key="ki" value="0.0" />
        <config key="kd" value="0.65" />
        <config key="imax" value="0.0" />
      </instance>
      <instance name="pid_j2">
        <config key="kp" value="95.0" />
        <config key="ki" value="0.0" />
        <config key="kd" value="0.65" />
        <config key="imax" value="0.0" />
      </instance>
      <instance name="pid_j3">
        <config key="kp" value="50.0" />
        <config key="ki" value="0.0" />
        <config key="kd" value="0.55" />
        <config key="imax" value="0.0" />
      </instance>
      <instance name="pid_j4">
        <config key="kp" value="10.0" />
        <config key="ki" value="0.0" />
        <config key="kd" value="0.2" />
        <config key="imax" value="0.0" />
      </instance>
      <instance name="pid_j5">
        <config key="kp" value="5.5" />
        <config key="ki" value="0.0" />
        <config key="kd" value="0.18" />
        <config key="imax" value="0.0" />
      </instance>
      <instance name="pid_j6">
        <config key="kp" value="10.0" />
        <config key="ki" value="0.0" />
        <config key="kd" value="0.28" />
        <config key="imax" value="0.0" />
      </instance>
    </plugin>
  </extension>
  <actuator>
    <general name="thrust1" site="rotor1" gear="0.0 0.0 1.0 0.0 0.0 -0.06" ctrlrange="0.0 28.0" dyntype="filterexact" dynprm="0.0125" actearly="true" />
    <general name="thrust2" site="rotor2" gear="0.0 0.0 1.0 0.0 0.0 -0.06" ctrlrange="0.0 28.0" dyntype="filterexact" dynprm="0.0125" actearly="true" />
    <general name="thrust3" site="rotor3" gear="0.0 0.0 1.0 0.0 0.0 0.06" ctrlrange="0.0 28.0" dyntype="filterexact" dynprm="0.0125" actearly="true" />
    <general name="thrust4" site="rotor4" gear="0.0 0.0 1.0 0.0 0.0 0.06" ctrlrange="0.0 28.0" dyntype="filterexact" dynprm="0.0125" actearly="true" />
    <plugin name="tau_j1" plugin="mujoco.pid" instance="pid_j1" joint="j1" actdim="0" />
    <plugin name="tau_j2" plugin="mujoco.pid" instance="pid_j2" joint="j2" actdim="0" />
    <plugin name="tau_j3" plugin="mujoco.pid" instance="pid_j3" joint="j3" actdim="0" />
    <plugin name="tau_j4" plugin="mujoco.pid" instance="pid_j4" joint="j4" actdim="0" />
    <plugin name="tau_j5" plugin="mujoco.pid" instance="pid_j5" joint="j5" actdim="0" />
    <plugin name="tau_j6" plugin="mujoco.pid" instance="pid_j6" joint="j6" actdim="0" />
    <motor name="ff_j1" joint="j1" gear="1" />
    <motor name="ff_j2" joint="j2" gear="1" />
    <motor name="ff_j3" joint="j3" gear="1" />
    <motor name="ff_j4" joint="j4" gear="1" />
    <motor name="ff_j5" joint="j5" gear="1" />
    <motor name="ff_j6" joint="j6" gear="1" />
  </actuator>
</mujoco>
