<!-- Scene for MuJoCo's viewer: the Empa span with its MR-STMD and shaker (empa_span.xml), plus ground,
     abutments, light and the overview camera (the cameras span_side and mr_stmd_closeup come
     with empa_span.xml).   python -m mujoco.viewer --mjcf models/scene.xml
     The span is attached, not included: MuJoCo 4.0.1 resolves the nested model files of an included
     file relative to the wrong folder when the path has a directory part. An attached model does not
     bring its <option>, so the physics options are repeated here; tests/test_models.py checks that
     they equal those of empa_span.xml. -->
<mujoco model="empa_span_scene">
  <compiler angle="radian" autolimits="true"/>

  <option timestep="0.001" integrator="implicitfast" gravity="0 0 0">
    <flag contact="disable"/>
  </option>

  <visual>
    <headlight diffuse="0.6 0.6 0.6" ambient="0.3 0.3 0.3" specular="0 0 0"/>
    <global azimuth="-120" elevation="-20"/>
  </visual>

  <asset>
    <model name="empa_span" file="empa_span.xml"/>
    <texture name="skybox" type="skybox" builtin="gradient" rgb1="0.55 0.7 0.85" rgb2="0.95 0.97 1" width="512" height="512"/>
    <texture name="ground" type="2d" builtin="checker" rgb1="0.35 0.42 0.3" rgb2="0.3 0.37 0.26" width="300" height="300"/>
    <material name="ground" texture="ground" texrepeat="8 8" reflectance="0"/>
  </asset>

  <worldbody>
    <light name="sun" pos="0 -4 8" dir="0 0.4 -1" directional="true"/>
    <geom name="ground" type="plane" size="20 20 0.1" material="ground" contype="0" conaffinity="0"/>
    <geom name="abutment_west" type="box" size="0.4 0.8 0.7" pos="-8.2 0 0.7" rgba="0.55 0.53 0.5 1" contype="0" conaffinity="0"/>
    <geom name="abutment_east" type="box" size="0.4 0.8 0.7" pos="8.2 0 0.7" rgba="0.55 0.53 0.5 1" contype="0" conaffinity="0"/>
    <camera name="overview" pos="4.5 -6.5 3.6" xyaxes="0.82 0.57 0 -0.22 0.32 0.92"/>
    <attach model="empa_span" body="deck" prefix=""/>
  </worldbody>
</mujoco>
