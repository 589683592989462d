<!--
  The X-Y table of xytable.xml with a compliant feed drive on each axis: the
  motor's rotor (with the screw and coupling) on a slide in screw units, the carriage on its
  slide, and the ball screw's axial spring between them as a fixed tendon.
  Numbers come from xytable/physics/params.py and xytable/physics/drive.py,
  their single source; xytable.physics.compliant_model.load_compliant_model
  refuses this file if they drift apart.  models/README.md says where each
  number comes from.

  The rotor's joint is a slide in screw units (its angle times lead / 2 pi),
  so that every state is in metres; the tendon's length, rotor minus
  carriage, is the nut's stretch on the screw.  Its springlength is the preloaded nut's, no
  dead band; a variant with backlash widens it at load (MjSpec).  The axial
  damper is the engine's, applied while the nut is in contact, so the tendon
  has none (MuJoCo's would act inside the gap too).
-->
<mujoco model="xytable compliant">
  <compiler angle="radian" autolimits="true"/>

  <!-- 31.25 us, 8 steps per 250 us sample: the Y axis' mode (1547 Hz) makes omega*h = 2.43 at 250 us, past
       semi-implicit Euler's limit of 2; at h/8 it is 0.30, and the mode's discrete frequency is 0.39% high
       (docs/compliant.md measures the choices).  Euler: the discretization the twin repeats. -->
  <option timestep="3.125e-05" integrator="Euler"/>

  <default>
    <default class="xytable">
      <geom contype="0" conaffinity="0" group="2"/>
      <joint type="slide" damping="0" frictionloss="0" range="-0.15 0.15" limited="true"/>
      <!-- gear = 2 pi / lead = 314.159265 rad/m on the rotor: ctrl is the motor torque in N.m, as on the
           rigid table; ctrlrange = Kt * I_max = 0.0754 N.m/A * 6.0 A = 0.4524 N.m. -->
      <motor gear="314.1592653589793" ctrlrange="-0.4524 0.4524" ctrllimited="true"/>
      <!-- k = 1 / (1/k_shaft + 1/k_nut + 1/k_bearing) = 1 / (1/187.03 + 1/250 + 1/500) N/um = 88.131 N/um. -->
      <tendon stiffness="88131422.93244031" damping="0"/>
      <default class="rotor">
        <!-- (Jm + Jl)(2 pi / lead)^2 = 13.916142 kg in screw units, the rigid table's armature: 1.0 kg of body
             (the rotor with its screw, which the X carriage carries on Y) and 12.916142 kg of armature.  A
             slide, not a hinge: MuJoCo's bias force on a hinge riding the X carriage is not exactly zero, and
             with backlash the twin must repeat MuJoCo to the bit (the rattling nut is chaotic). -->
        <joint type="slide" armature="12.916142205535994" limited="false"/>
      </default>
      <default class="screw">
        <geom type="cylinder" size="0.01 0.2" rgba="0.35 0.35 0.38 1"/>
      </default>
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

      <!-- The X motor's rotor and screw: the screw is drawn fixed along X under the carriage. -->
      <geom name="x_screw" class="screw" pos="0 0 0.03" quat="0.7071067811865476 0 0.7071067811865476 0"/>
      <body name="x_rotor" pos="-0.25 0 0.03">
        <joint name="x_rotor" class="rotor" axis="1 0 0"/>
        <inertial pos="0 0 0" mass="1.0" diaginertia="0.001 0.02 0.02"/>
      </body>

      <!-- X carriage: with the Y rotor, 2.0 kg, as on the rigid table. -->
      <body name="x_carriage" pos="0 0 0.04">
        <joint name="x" axis="1 0 0"/>
        <inertial pos="0 0 0" mass="1.0" diaginertia="0.01 0.001 0.01"/>
        <geom name="x_carriage_plate" class="carriage" size="0.06 0.2 0.01"/>
        <geom name="y_rail" class="rail" pos="0 0 0.015" size="0.01 0.2 0.005"/>

        <geom name="y_screw" class="screw" pos="0.03 0 0.02" size="0.008 0.18"
              quat="0.7071067811865476 0.7071067811865476 0 0"/>
        <body name="y_rotor" pos="0.03 -0.2 0.02">
          <joint name="y_rotor" class="rotor" axis="0 1 0"/>
          <inertial pos="0 0 0" mass="1.0" diaginertia="0.02 0.001 0.02"/>
        </body>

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

  <!-- The nut's stretch: rotor minus carriage, both in metres of travel. -->
  <tendon>
    <fixed name="x_screw" class="xytable" springlength="0 0">
      <joint joint="x_rotor" coef="1"/>
      <joint joint="x" coef="-1"/>
    </fixed>
    <fixed name="y_screw" class="xytable" springlength="0 0">
      <joint joint="y_rotor" coef="1"/>
      <joint joint="y" coef="-1"/>
    </fixed>
  </tendon>

  <!-- At rest in the middle of the travel, the nut centred in its play. -->
  <keyframe>
    <key name="home" qpos="0 0 0 0" qvel="0 0 0 0" ctrl="0 0"/>
  </keyframe>

  <actuator>
    <motor name="x_motor" class="xytable" joint="x_rotor"/>
    <motor name="y_motor" class="xytable" joint="y_rotor"/>
  </actuator>
</mujoco>
