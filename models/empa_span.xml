<!-- Empa cable-stayed footbridge (15.6 m main span), reduced to its first vertical bending mode at
     the anti-node, with the MR-STMD prototype and the shaker attached. SI units: m, kg, s, N, rad.
     Nominal parameters (docs/model.md §1); twin/model.py sets the preset's numbers from twin/parameters.py. -->
<mujoco model="empa_span">
  <compiler angle="radian" autolimits="true"/>

  <!-- Gravity off: the model is linear about its static equilibrium, so gravity would only add a static
       sag (and a spring preload) and change no dynamics. Contacts off: no part touches another. -->
  <option timestep="0.001" integrator="implicitfast" gravity="0 0 0">
    <flag contact="disable"/>
  </option>

  <!-- Rendering only (dm_control's physics.render, twin view --video): a brighter headlight. -->
  <visual>
    <headlight diffuse="0.7 0.7 0.7" ambient="0.35 0.35 0.35" specular="0 0 0"/>
  </visual>

  <asset>
    <model name="mr_stmd" file="mr_stmd.xml"/>
    <model name="shaker" file="shaker.xml"/>
  </asset>

  <default>
    <default class="empa_span">
      <geom contype="0" conaffinity="0" group="2" mass="0"/>
      <site group="4" size="0.01"/>
    </default>
  </default>

  <worldbody>
    <!-- Modal coordinate x1 = vertical displacement of the deck at the anti-node. The deck body carries
         the modal mass m1 less the rotor's mass, which rides on the deck too (the total is m1). -->
    <body name="deck" pos="0 0 1.5" childclass="empa_span">
      <inertial pos="0 0 0" mass="1678" diaginertia="1 1 1"/>
      <!-- stiffness k1 = m1 (2 pi f1)^2 = 656.4e3 N/m, damping c1 = 2 zeta1 m1 omega1 = 265.7 N s/m -->
      <joint name="deck_vertical" type="slide" axis="0 0 1" stiffness="656400" damping="265.7"/>
      <geom name="deck_slab" type="box" size="7.8 0.6 0.08" rgba="0.62 0.64 0.66 1"/>
      <site name="anti_node" pos="0 0 0.08"/>
      <frame name="mr_stmd_mount" pos="-0.56 0.25 0.08">
        <attach model="mr_stmd" body="rack" prefix="mr_stmd/"/>
      </frame>
      <frame name="shaker_mount" pos="2.5 0 0.08">
        <attach model="shaker" body="base" prefix="shaker/"/>
      </frame>
      <!-- Close-up of the MR-STMD from the side (-y), riding with the deck: it shows the stroke x_d, the
           mass against its rack and the cantilever turning. Cameras only: no physical number. -->
      <camera name="mr_stmd_closeup" pos="0.1 -1.5 0.55" xyaxes="1 0 0 0 0.12 1" fovy="45"/>
    </body>
    <!-- The whole span from the side (-y), fixed to the ground: the deck's bending motion x1. -->
    <camera name="span_side" pos="0 -17 3.2" xyaxes="1 0 0 0 0.1 1" fovy="45"/>
  </worldbody>

  <sensor>
    <jointpos name="deck_displacement" joint="deck_vertical"/>
    <jointvel name="deck_velocity" joint="deck_vertical"/>
  </sensor>
</mujoco>
