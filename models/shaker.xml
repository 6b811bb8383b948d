<!-- Electrodynamic shaker on the deck (TIRA, shaking mass 32.5 kg; docs/model.md §1). SI units: m, kg, s, N. -->
<!-- The armature slides vertically relative to the shaker body; the drive force acts between them,
     so the deck receives the reaction of the shaking mass: the disturbing force is minus its mass
     times its absolute acceleration, which is what the experiments measured (eq. 28). -->
<mujoco model="shaker">
  <compiler angle="radian" autolimits="true"/>

  <option timestep="0.001" integrator="implicitfast" gravity="0 0 0">
    <flag contact="disable"/>
  </option>

  <default>
    <default class="shaker">
      <geom contype="0" conaffinity="0" group="2" mass="0"/>
      <site group="4" size="0.01"/>
    </default>
  </default>

  <worldbody>
    <body name="base" childclass="shaker">
      <geom name="stator" type="cylinder" size="0.16 0.12" pos="0 0 0.12" rgba="0.25 0.25 0.28 1"/>
      <body name="armature" pos="0 0 0.3">
        <inertial pos="0 0 0" mass="32.5" diaginertia="0.2 0.2 0.2"/>
        <joint name="armature_stroke" type="slide" axis="0 0 1"/>
        <geom name="shaking_mass" type="cylinder" size="0.13 0.06" rgba="0.9 0.55 0.1 1"/>
        <site name="accelerometer" pos="0 0 0.06"/>
      </body>
    </body>
  </worldbody>

  <actuator>
    <!-- Drive force of the amplifier and coil, N, between stator and armature. -->
    <motor name="drive" joint="armature_stroke" gear="1"/>
  </actuator>

  <sensor>
    <accelerometer name="armature_acceleration" site="accelerometer"/>
    <jointpos name="armature_stroke" joint="armature_stroke"/>
    <jointvel name="armature_velocity" joint="armature_stroke"/>
  </sensor>
</mujoco>
