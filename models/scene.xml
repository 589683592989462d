<!-- The X-Y table in a lit scene with a camera, for rendering. -->
<mujoco model="xytable scene">
  <include file="xytable.xml"/>

  <visual>
    <headlight diffuse="0.5 0.5 0.5" ambient="0.3 0.3 0.3" specular="0 0 0"/>
    <global offwidth="1920" offheight="1080"/>
  </visual>

  <asset>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.25 0.27 0.3" rgb2="0.2 0.22 0.25"
             width="512" height="512" mark="edge" markrgb="0.35 0.37 0.4"/>
    <material name="grid" texture="grid" texrepeat="4 4" reflectance="0.05"/>
  </asset>

  <worldbody>
    <light name="key" pos="0.4 -0.6 1.2" dir="-0.3 0.5 -1" diffuse="0.7 0.7 0.7"/>
    <geom name="floor" type="plane" size="1 1 0.05" material="grid" contype="0" conaffinity="0"/>
    <!-- Looks down on the work plate from the front, so the tool's path reads as an X-Y plot. -->
    <camera name="overview" pos="0.0 -0.55 0.65" xyaxes="1 0 0 0 0.76 0.65"/>
    <camera name="top" pos="0 0 0.8" xyaxes="1 0 0 0 1 0"/>
    <!-- Close on the tool (at z = 0.05 + 0.04 + 0.03 + 0.05 = 0.17 m) over the 10 mm step square:
         it looks along (0, 0.095, -0.12) from 0.15 m away; y axis = view z x (1 0 0). -->
    <camera name="closeup" pos="0.005 -0.09 0.29" xyaxes="1 0 0 0 0.784 0.62"/>
  </worldbody>
</mujoco>
