<!--
  Two-axis X-Y positioning table of Chung, Kyura and Gotanda (Table 1), for
  friction studies.  Numbers come from xytable/physics/params.py, their single
  source; xytable.physics.model.load_model refuses this file if they drift
  apart.  models/README.md says where each number comes from.

  Each axis: a DC motor (Jm = 0.235 kg.cm^2) on a 20 mm lead ball screw with
  load inertia Jl = 1.175 kg.cm^2, driving a carriage on a slide joint.  The Y
  carriage rides on the X carriage, so the X motor moves both.

  Friction and damping are zero here on purpose: the Karnopp/Stribeck friction
  of Eqs. 2-6 (or another plant friction law) is injected by xytable's step
  into qfrc_passive.
-->
<mujoco model="xytable">
  <compiler angle="radian" autolimits="true"/>

  <!-- 250 us: the paper's sampling time.  Euler is semi-implicit (velocity
       first, then position), the discretization the analytic twin repeats. -->
  <option timestep="0.00025" integrator="Euler"/>

  <default>
    <default class="xytable">
      <geom contype="0" conaffinity="0" group="2"/>
      <!-- armature = (Jm + Jl) * (2 pi / lead)^2
                    = (0.235 + 1.175)e-4 kg.m^2 * (2 pi / 0.020 m)^2 = 13.916142 kg -->
      <joint type="slide" armature="13.916142205535994" damping="0" frictionloss="0"
             range="-0.15 0.15" limited="true"/>
      <!-- gear = 2 pi / lead = 2 pi / 0.020 m = 314.159265 rad/m: ctrl is the motor torque in N.m.
           ctrlrange = Kt * I_max = 0.0754 N.m/A * 6.0 A = 0.4524 N.m (142.1 N at the carriage). -->
      <motor gear="314.1592653589793" ctrlrange="-0.4524 0.4524" ctrllimited="true"/>
      <default class="frame">
        <geom type="box" rgba="0.55 0.57 0.6 1"/>
      </default>
      <default class="rail">
        <geom type="box" rgba="0.8 0.8 0.82 1"/>
      </default>
      <default class="carriage">
        <geom type="box" rgba="0.2 0.4 0.7 1"/>
      </default>
    </default>
  </default>

  <worldbody>
    <body name="base" childclass="xytable" pos="0 0 0.05">
      <geom name="base_plate" class="frame" size="0.3 0.3 0.02"/>
      <geom name="x_rail_left" class="rail" pos="0 -0.1 0.025" size="0.3 0.01 0.005"/>
      <geom name="x_rail_right" class="rail" pos="0 0.1 0.025" size="0.3 0.01 0.005"/>

      <!-- X carriage: 2.0 kg, carries the Y motor, screw and rails.  Its
           travel of +-150 mm stays inside the +-512 mm of the 12-bit,
           0.25 mm position converter. -->
      <body name="x_carriage" pos="0 0 0.04">
        <joint name="x" axis="1 0 0"/>
        <inertial pos="0 0 0" mass="2.0" diaginertia="0.01 0.001 0.01"/>
        <geom name="x_carriage_plate" class="carriage" size="0.06 0.2 0.01"/>
        <geom name="y_rail" class="rail" pos="0 0 0.015" size="0.01 0.2 0.005"/>

        <!-- Y carriage with its work plate: 1.0 kg. -->
        <body name="y_carriage" pos="0 0 0.03">
          <joint name="y" axis="0 1 0"/>
          <inertial pos="0 0 0" mass="1.0" diaginertia="0.001 0.001 0.002"/>
          <geom name="y_carriage_plate" class="carriage" size="0.05 0.05 0.01" rgba="0.75 0.35 0.2 1"/>
          <geom name="spindle" type="cylinder" pos="0 0 0.03" size="0.008 0.02" rgba="0.3 0.3 0.3 1"/>
          <!-- The tool point: its path is the trace. -->
          <site name="tool" pos="0 0 0.05" size="0.004" rgba="1 0.9 0 1"/>
        </body>
      </body>
    </body>
  </worldbody>

  <!-- The table at rest in the middle of its travel, where every path is centred. -->
  <keyframe>
    <key name="home" qpos="0 0" qvel="0 0" ctrl="0 0"/>
  </keyframe>

  <actuator>
    <motor name="x_motor" class="xytable" joint="x"/>
    <motor name="y_motor" class="xytable" joint="y"/>
  </actuator>
</mujoco>
