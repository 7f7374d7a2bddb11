<mujoco model="wallbot">
  <include file="robot.xml" />
  <option gravity="0 -9.80665 4.28662e-07" />
  <visual>
    <global offwidth="1280" offheight="960" />
    <headlight ambient="0.3 0.3 0.3" />
  </visual>
  <asset>
    <texture type="2d" colorspace="auto" name="wall" builtin="checker" mark="edge" rgb1="0.78 0.78 0.75" rgb2="0.7 0.7 0.67" markrgb="0.5 0.5 0.5" width="300" height="300" />
    <texture type="skybox" colorspace="auto" name="skybox" builtin="gradient" rgb1="0.3 0.5 0.7" rgb2="0 0 0" width="512" height="3072" />
    <material name="wall" texture="wall" texrepeat="10 10" texuniform="true" />
  </asset>
  <worldbody>
    <geom name="wall" size="1.5 1.5 0.01" type="plane" contype="0" conaffinity="0" friction="0.6" rgba="0.75 0.75 0.72 1" material="wall" />
    <light name="key" pos="0.3 -0.6 1.2" dir="-0.17609 0.440225 -0.880451" type="directional" />
  </worldbody>
  <contact>
    <pair geom1="wall" geom2="torso_plate" friction="0.6 0.6" solreffriction="0.004 1" />
    <pair geom1="wall" geom2="leg0_cup" friction="0.6 0.6" solreffriction="0.004 1" margin="0.0005" />
    <pair geom1="wall" geom2="leg0_seal" friction="0.6 0.6" solreffriction="0.004 1" margin="0.0005" />
    <pair geom1="wall" geom2="leg1_cup" friction="0.6 0.6" solreffriction="0.004 1" margin="0.0005" />
    <pair geom1="wall" geom2="leg1_seal" friction="0.6 0.6" solreffriction="0.004 1" margin="0.0005" />
    <pair geom1="wall" geom2="leg2_cup" friction="0.6 0.6" solreffriction="0.004 1" margin="0.0005" />
    <pair geom1="wall" geom2="leg2_seal" friction="0.6 0.6" solreffriction="0.004 1" margin="0.0005" />
    <pair geom1="wall" geom2="leg3_cup" friction="0.6 0.6" solreffriction="0.004 1" margin="0.0005" />
    <pair geom1="wall" geom2="leg3_seal" friction="0.6 0.6" solreffriction="0.004 1" margin="0.0005" />
  </contact>
</mujoco>
