<mujoco model="aerial_manipulator_paper">
  <compiler angle="radian" autolimits="true" />
  <option timestep="0.001" integrator="Euler" gravity="0.0 0.0 -9.81">
    <flag eulerdamp="disable" />
  </option>
  <worldbody>
    <body name="base" pos="0 0 1.5">
      <freejoint name="base_free" />
      <inertial pos="0 0 0" mass="5.4" fullinertia="0.19219193694686523 0.18949893697165318 0.30537655539999997 0.0 0.0 0.0" />
      <geom name="hub" type="box" size="0.13 0.13 0.03" pos="-6.450601369928571e-19 -1.7707029258489186e-18 0.004296296296296293" quat="1.0 0.0 0.0 0.0" rgba="0.25 0.25 0.3 1" contype="2" conaffinity="1" />
      <geom name="battery" type="box" size="0.1 0.05 0.035" pos="-6.450601369928571e-19 -1.7707029258489186e-18 0.0692962962962963" quat="1.0 0.0 0.0 0.0" rgba="0.25 0.25 0.3 1" contype="2" conaffinity="1" />
      <geom name="avionics" type="box" size="0.075 0.06 0.025" pos="-6.450601369928571e-19 -1.7707029258489186e-18 -0.05070370370370371" quat="1.0 0.0 0.0 0.0" rgba="0.25 0.25 0.3 1" contype="2" conaffinity="1" />
      <geom name="motor1" type="box" size="0.035 0.035 0.03" pos="0.3182 -0.3182 0.03429629629629629" quat="1.0 0.0 0.0 0.0" rgba="0.25 0.25 0.3 1" contype="2" conaffinity="1" />
      <geom name="motor2" type="box" size="0.035 0.035 0.03" pos="-0.3182 0.3182 0.03429629629629629" quat="1.0 0.0 0.0 0.0" rgba="0.25 0.25 0.3 1" contype="2" conaffinity="1" />
      <geom name="motor3" type="box" size="0.035 0.035 0.03" pos="0.3182 0.3182 0.03429629629629629" quat="1.0 0.0 0.0 0.0" rgba="0.25 0.25 0.3 1" contype="2" conaffinity="1" />
      <geom name="motor4" type="box" size="0.035 0.035 0.03" pos="-0.3182 -0.3182 0.03429629629629629" quat="1.0 0.0 0.0 0.0" rgba="0.25 0.25 0.3 1" contype="2" conaffinity="1" />
      <geom name="boom1" type="box" size="0.175 0.015 0.015" pos="0.19445 -0.19445 0.004296296296296293" quat="0.9238795331613604 0.0 0.0 -0.3826834307956733" rgba="0.25 0.25 0.3 1" contype="2" conaffinity="1" />
      <geom name="boom2" type="box" size="0.175 0.015 0.015" pos="-0.19445 0.19445 0.004296296296296293" quat="0.9238795331613604 0.0 0.0 -0.3826834307956733" rgba="0.25 0.25 0.3 1" contype="2" conaffinity="1" />
      <geom name="boom3" type="box" size="0.175 0.015 0.015" pos="0.19445 0.19445 0.004296296296296293" quat="0.9238795331613604 0.0 0.0 0.3826834307956733" rgba="0.25 0.25 0.3 1" contype="2" conaffinity="1" />
      <geom name="boom4" type="box" size="0.175 0.015 0.015" pos="-0.19445 -0.19445 0.004296296296296293" quat="0.9238795331613604 0.0 0.0 0.3826834307956733" rgba="0.25 0.25 0.3 1" contype="2" conaffinity="1" />
      <geom name="skid_left" type="box" size="0.25 0.0125 0.0125" pos="-6.450601369928571e-19 0.18 -0.2957037037037037" quat="1.0 0.0 0.0 0.0" rgba="0.25 0.25 0.3 1" contype="2" conaffinity="1" />
      <geom name="skid_right" type="box" size="0.25 0.0125 0.0125" pos="-6.450601369928571e-19 -0.18 -0.2957037037037037" quat="1.0 0.0 0.0 0.0" rgba="0.25 0.25 0.3 1" contype="2" conaffinity="1" />
      <geom name="leg_fl" type="box" size="0.01 0.01 0.135" pos="0.12 0.18 -0.1607037037037037" quat="1.0 0.0 0.0 0.0" rgba="0.25 0.25 0.3 1" contype="2" conaffinity="1" />
      <geom name="leg_fr" type="box" size="0.01 0.01 0.135" pos="0.12 -0.18 -0.1607037037037037" quat="1.0 0.0 0.0 0.0" rgba="0.25 0.25 0.3 1" contype="2" conaffinity="1" />
      <geom name="leg_rl" type="box" size="0.01 0.01 0.135" pos="-0.12 0.18 -0.1607037037037037" quat="1.0 0.0 0.0 0.0" rgba="0.25 0.25 0.3 1" contype="2" conaffinity="1" />
      <geom name="leg_rr" type="box" size="0.01 0.01 0.135" pos="-0.12 -0.18 -0.1607037037037037" quat="1.0 0.0 0.0 0.0" rgba="0.25 0.25 0.3 1" contype="2" conaffinity="1" />
      <site name="rotor1" pos="0.3182 -0.3182 0.0692962962962963" type="cylinder" size="0.2286 0.004" rgba="0.8 0.2 0.2 0.3" />
      <site name="rotor2" pos="-0.3182 0.3182 0.0692962962962963" type="cylinder" size="0.2286 0.004" rgba="0.8 0.2 0.2 0.3" />
      <site name="rotor3" pos="0.3182 0.3182 0.0692962962962963" type="cylinder" size="0.2286 0.004" rgba="0.2 0.2 0.8 0.3" />
      <site name="rotor4" pos="-0.3182 -0.3182 0.0692962962962963" type="cylinder" size="0.2286 0.004" rgba="0.2 0.2 0.8 0.3" />
      <site name="imu" pos="0 0 0" size="0.01" />
      <body name="arm_base" pos="-6.450601369928571e-19 -1.7707029258489186e-18 -0.0757037037037037" quat="1.1423625238904151e-15 0.7071067811865462 -0.7071067811865488 -1.1423625238904192e-15">
        <inertial pos="0.0 -0.0002 0.0396" mass="0.42" fullinertia="0.0006532431126147899 0.0006554760753987433 0.00039340744320927985 0.0 0.0 -1.5427742870952153e-06" />
        <geom type="capsule" fromto="0.0 0.0 0.0 0.0 0.0 0.097" size="0.04" rgba="0.85 0.85 0.9 1" contype="2" conaffinity="1" />
        <body name="link_a" pos="-0.00018 0.0 0.097" quat="1.0 0.0 0.0 0.0">
          <inertial pos="0.029 0.0 0.0307" mass="0.54" fullinertia="0.00046603174603174603 0.0006644444444444445 0.0006482539682539683 0.0 -0.00017206349206349208 0.0" />
          <joint name="j1" type="hinge" axis="0.0 0.0 1.0" range="-3.14 3.14" damping="0.05" frictionloss="0.01" armature="0.01" actuatorfrcrange="-20.0 20.0" />
          <geom type="capsule" fromto="0.0 0.0 0.0 0.0762 0.0 0.0397" size="0.035" rgba="0.8 0.82 0.93 1" contype="2" conaffinity="1" />
          <body name="link_b" pos="0.07618 0.0 0.03971" quat="0.49999999999999817 0.5 0.5000000000000018 0.5">
            <inertial pos="0.0 0.1103 0.0068" mass="0.41" fullinertia="0.0029766455194290245 0.00023296193497224422 0.003031919111816019 0.0 0.0 0.0002189809674861221" />
            <joint name="j2" type="hinge" axis="0.0 0.0 1.0" range="-1.0 1.0" damping="0.05" frictionloss="0.01" armature="0.01" actuatorfrcrange="-20.0 20.0" />
            <geom type="capsule" fromto="0.0 0.0 0.0 0.0 0.2104 0.0" size="0.03" rgba="0.9 0.92 0.93 1" contype="2" conaffinity="1" />
            <body name="link_c" pos="0.0 0.21038 -0.041" quat="1.6155445744325867e-15 -1.0 0.0 0.0">
              <inertial pos="0.0 -0.0269 0.0271" mass="0.28" fullinertia="0.00026057976653696497 0.00016900778210116732 0.00023799999999999998 0.0 0.0 7.302334630350194e-05" />
              <joint name="j3" type="hinge" axis="0.0 0.0 1.0" range="-1.2 1.2" damping="0.03" frictionloss="0.01" armature="0.005" actuatorfrcrange="-10.0 10.0" />
              <geom type="capsule" fromto="0.0 0.0 0.0 0.0 -0.0659 0.035" size="0.028" rgba="0.8 0.82 0.93 1" contype="2" conaffinity="1" />
              <body name="link_d" pos="0.0 -0.065909 0.035" quat="0.49999999999999817 0.5 0.5 -0.5000000000000018">
                <inertial pos="0.0437 0.0 0.059" mass="0.4" fullinertia="0.000808116883116883 0.0010724025974025973 0.00045844155844155843 0.0 -0.0003607142857142857 0.0" />
                <joint name="j4" type="hinge" axis="0.0 0.0 1.0" range="-3.14 3.14" damping="0.01" frictionloss="0.01" armature="0.002" actuatorfrcrange="-4.0 4.0" />
                <geom type="capsule" fromto="0.0 0.0 0.0 0.035 0.0 0.124" size="0.025" rgba="0.9 0.92 0.93 1" contype="2" conaffinity="1" />
                <body name="link_e" pos="0.035 -9e-05 0.124" quat="-3.83026943495679e-15 -0.7071067811865475 -1.27675647831893e-15 0.7071067811865475">
                  <inertial pos="-0.0269 0.0 0.0271" mass="0.103" fullinertia="6.217071984435799e-05 9.585612840466926e-05 8.754999999999999e-05 0.0 2.686215953307393e-05 0.0" />
                  <joint name="j5" type="hinge" axis="0.0 0.0 1.0" range="-2.9 2.9" damping="0.01" frictionloss="0.01" armature="0.002" actuatorfrcrange="-4.0 4.0" />
                  <geom type="capsule" fromto="0.0 0.0 0.0 -0.0659 0.0 0.035" size="0.022" rgba="0.8 0.82 0.93 1" contype="2" conaffinity="1" />
                  <body name="link_f" pos="-0.065909 0.0 0.035" quat="1.1423625238904151e-15 0.7071067811865462 1.1423625238904192e-15 -0.7071067811865488">
                    <inertial pos="-0.0001 0.0 0.0025" mass="0.17" fullinertia="9.92872340425532e-06 9.802127659574469e-06 1.9043617021276595e-05 0.0 0.0 0.0" />
                    <joint name="j6" type="hinge" axis="0.0 0.0 1.0" range="-3.14 3.14" damping="0.01" frictionloss="0.01" armature="0.002" actuatorfrcrange="-4.0 4.0" />
                    <geom type="capsule" fromto="0.0 0.0 0.0 0.0 0.0 0.01" size="0.025" rgba="0.9 0.92 0.93 1" contype="2" conaffinity="1" />
                    <body name="gripper" pos="0.0 0.0 0.0" quat="1.0 0.0 0.0 0.0">
                      <inertial pos="0.0 3.1595546028470784e-19 0.04650485436893205" mass="0.20599999999999996" fullinertia="0.00032151682847896435 0.00025228216181229777 0.00013179866666666667 0.0 0.0 0.0" />
                      <geom name="palm" type="box" size="0.0275 0.0225 0.0225" pos="0.0 0.0 0.0225" quat="1.0 0.0 0.0 0.0" rgba="0.15 0.15 0.15 1" contype="2" conaffinity="1" />
                      <geom name="finger_l" type="box" size="0.006 0.01 0.035" pos="0.0 0.03 0.08" quat="1.0 0.0 0.0 0.0" rgba="0.15 0.15 0.15 1" contype="2" conaffinity="1" />
                      <geom name="finger_r" type="box" size="0.006 0.01 0.035" pos="0.0 -0.03 0.08" quat="1.0 0.0 0.0 0.0" rgba="0.15 0.15 0.15 1" contype="2" conaffinity="1" />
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
        <config key="kp" value="120.0" />
        <config key="ki" value="60.0" />
        <config key="kd" value="4.0" />
        <config key="imax" value="5.0" />
      </instance>
      <instance name="pid_j2">
        <config key="kp" value="150.0" />
        <config key="ki" value="150.0" />
        <config key="kd" value="6.0" />
        <config key="imax" value="8.0" />
      </instance>
      <instance name="pid_j3">
        <config key="kp" value="60.0" />
        <config key="ki" value="60.0" />
        <config key="kd" value="2.0" />
        <config key="imax" value="4.0" />
      </instance>
      <instance name="pid_j4">
        <config key="kp" value="12.0" />
        <config key="ki" value="6.0" />
        <config key="kd" value="0.35" />
        <config key="imax" value="1.0" />
      </instance>
      <instance name="pid_j5">
        <config key="kp" value="8.0" />
        <config key="ki" value="4.0" />
        <config key="kd" value="0.25" />
        <config key="imax" value="1.0" />
      </instance>
      <instance name="pid_j6">
        <config key="kp" value="6.0" />
        <config key="ki" value="3.0" />
        <config key="kd" value="0.2" />
        <config key="imax" value="1.0" />
      </instance>
    </plugin>
  </extension>
  <actuator>
    <general name="thrust1" site="rotor1" gear="0.0 0.0 1.0 0.0 0.0 -0.025" ctrlrange="0.0 41.3" dyntype="filterexact" dynprm="0.05" actearly="true" />
    <general name="thrust2" site="rotor2" gear="0.0 0.0 1.0 0.0 0.0 -0.025" ctrlrange="0.0 41.3" dyntype="filterexact" dynprm="0.05" actearly="true" />
    <general name="thrust3" site="rotor3" gear="0.0 0.0 1.0 0.0 0.0 0.025" ctrlrange="0.0 41.3" dyntype="filterexact" dynprm="0.05" actearly="true" />
    <general name="thrust4" site="rotor4" gear="0.0 0.0 1.0 0.0 0.0 0.025" ctrlrange="0.0 41.3" dyntype="filterexact" dynprm="0.05" actearly="true" />
    <plugin name="tau_j1" plugin="mujoco.pid" instance="pid_j1" joint="j1" actdim="1" />
    <plugin name="tau_j2" plugin="mujoco.pid" instance="pid_j2" joint="j2" actdim="1" />
    <plugin name="tau_j3" plugin="mujoco.pid" instance="pid_j3" joint="j3" actdim="1" />
    <plugin name="tau_j4" plugin="mujoco.pid" instance="pid_j4" joint="j4" actdim="1" />
    <plugin name="tau_j5" plugin="mujoco.pid" instance="pid_j5" joint="j5" actdim="1" />
    <plugin name="tau_j6" plugin="mujoco.pid" instance="pid_j6" joint="j6" actdim="1" />
    <motor name="ff_j1" joint="j1" gear="1" />
    <motor name="ff_j2" joint="j2" gear="1" />
    <motor name="ff_j3" joint="j3" gear="1" />
    <motor name="ff_j4" joint="j4" gear="1" />
    <motor name="ff_j5" joint="j5" gear="1" />
    <motor name="ff_j6" joint="j6" gear="1" />
  </actuator>
</mujoco>
