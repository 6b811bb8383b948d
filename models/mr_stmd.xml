<!-- MR-STMD prototype of Weber & Maslanka (2014), figure 1(b). SI units: m, kg, s, N, rad. -->
<!-- Values below are the nominal ones; twin/model.py sets every physical number from
     twin/parameters.py (the single source), so the XML and the Python presets cannot drift apart
     silently (tests/test_models.py checks that they agree). -->
<mujoco model="mr_stmd">
  <compiler angle="radian" autolimits="true"/>

  <option timestep="0.001" integrator="implicitfast" gravity="0 0 0">
    <flag contact="disable"/>
  </option>

  <custom>
    <!-- Maximum torque of the rotational MR damper at the maximum constant current of 2 A (docs/model.md §1). -->
    <numeric name="rated_torque" data="45"/>
    <!-- Maximum damper force at the mass, about 40 N (docs/model.md §1). lever_arm = 45 N m / 40 N = 1.125 m. -->
    <numeric name="rated_force" data="40"/>
  </custom>

  <default>
    <default class="mr_stmd">
      <geom contype="0" conaffinity="0" group="2"/>
      <site group="4" size="0.01"/>
      <default class="frame">
        <geom type="box" rgba="0.45 0.47 0.5 1" mass="0"/>
      </default>
      <default class="spring">
        <!-- Each of the four compression springs carries a quarter of k2 = 9966 N/m. -->
        <tendon stiffness="2491.5" width="0.012" rgba="0.85 0.75 0.2 1"/>
      </default>
    </default>
  </default>

  <worldbody>
    <!-- The rack is fixed to the deck; in the stand-alone file it is fixed to the world. -->
    <body name="rack" childclass="mr_stmd">
      <geom name="rack_base" class="frame" size="0.72 0.14 0.01" pos="0.56 0 0.01"/>
      <geom name="rack_post_rotor" class="frame" size="0.03 0.03 0.17" pos="0 0 0.17"/>
      <geom name="rack_post_mass" class="frame" size="0.02 0.14 0.2" pos="1.3 0 0.2"/>

      <!-- Rotational MR damper: rotor on a hinge about -y (so +theta lifts the cantilever tip on +x).
           The inertial is the rotor plus the cantilever beam about the hinge axis (see models/README.md). -->
      <body name="rotor" pos="0 0 0.3">
        <inertial pos="0 0 0" mass="3.0" diaginertia="0.9 0.9 0.9"/>
        <joint name="rotor_angle" type="hinge" axis="0 -1 0"/>
        <geom name="damper_housing" type="cylinder" size="0.07 0.04" zaxis="0 1 0" rgba="0.2 0.3 0.6 1" mass="0"/>
        <geom name="cantilever" type="capsule" fromto="0 0 0 1.125 0 0" size="0.008" rgba="0.7 0.7 0.75 1" mass="0"/>
      </body>

      <!-- Seat of the four springs, directly below the mass at the cantilever tip. -->
      <body name="spring_seat" pos="1.125 0 0">
        <site name="spring_1_lower" pos="0.06 0.05 0.02"/>
        <site name="spring_2_lower" pos="-0.06 0.05 0.02"/>
        <site name="spring_3_lower" pos="-0.06 -0.05 0.02"/>
        <site name="spring_4_lower" pos="0.06 -0.05 0.02"/>
      </body>

      <!-- The moving mass at the cantilever tip; x_d is the slide coordinate. -->
      <body name="mass" pos="1.125 0 0.3">
        <inertial pos="0 0 0" mass="25.6" diaginertia="0.1 0.1 0.1"/>
        <joint name="stroke" type="slide" axis="0 0 1"/>
        <geom name="mass_block" type="box" size="0.1 0.09 0.06" rgba="0.75 0.15 0.12 1" mass="0"/>
        <site name="spring_1_upper" pos="0.06 0.05 -0.06"/>
        <site name="spring_2_upper" pos="-0.06 0.05 -0.06"/>
        <site name="spring_3_upper" pos="-0.06 -0.05 -0.06"/>
        <site name="spring_4_upper" pos="0.06 -0.05 -0.06"/>
        <site name="lvdt" pos="0 0 0"/>
      </body>
    </body>
  </worldbody>

  <tendon>
    <!-- Rest length = length at qpos0 (springlength -1), so x_d = 0 is the unloaded position. -->
    <spatial name="spring_1" class="spring"><site site="spring_1_lower"/><site site="spring_1_upper"/></spatial>
    <spatial name="spring_2" class="spring"><site site="spring_2_lower"/><site site="spring_2_upper"/></spatial>
    <spatial name="spring_3" class="spring"><site site="spring_3_lower"/><site site="spring_3_upper"/></spatial>
    <spatial name="spring_4" class="spring"><site site="spring_4_lower"/><site site="spring_4_upper"/></spatial>
  </tendon>

  <equality>
    <!-- Cantilever kinematics: rotor_angle = stroke / lever_arm (1/1.125 = 0.888889).
         Hardened solref/solimp (checked against an exact linear reference of the coupled rotor): the default softness lets the rotor lag the
         mass by ~8 % of the stroke; solref[0] = 2 * timestep is the stiffest value MuJoCo accepts. -->
    <joint name="cantilever_coupling" joint1="rotor_angle" joint2="stroke" polycoef="0 0.888889 0 0 0"
           solref="0.002 1" solimp="0.99 0.999 0.001 0.5 2"/>
    <!-- Locks the mass to the rack (controller 'none' of the twin: MR-STMD locked to the deck). -->
    <joint name="stroke_lock" joint1="stroke" polycoef="0 0 0 0 0" active="false"
           solref="0.002 1" solimp="0.99 0.999 0.001 0.5 2"/>
  </equality>

  <actuator>
    <!-- The MR damper torque on the rotor, N m. A damper force f against the relative motion
         (+f on the deck, -f on the mass) is the torque -f * lever_arm. Not limited here: the ideal
         damper of the paper's simulations has no limit; the real damper model saturates itself. -->
    <motor name="damper_torque" joint="rotor_angle" gear="1"/>
  </actuator>

  <sensor>
    <jointpos name="stroke" joint="stroke"/>
    <jointvel name="stroke_velocity" joint="stroke"/>
    <jointpos name="rotor_angle" joint="rotor_angle"/>
    <actuatorfrc name="damper_torque" actuator="damper_torque"/>
  </sensor>
</mujoco>
