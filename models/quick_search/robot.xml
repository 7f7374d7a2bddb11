<mujoco model="wallbot">
  <compiler angle="radian" inertiafromgeom="false"/>

  <option impratio="10" integrator="implicitfast" cone="elliptic"/>

  <size nkey="1"/>

  <worldbody>
    <body name="torso" pos="0 0 0.07">
      <inertial pos="0 0 0.0106398" mass="1.0504" diaginertia="0.0042487 0.00219972 0.00602222"/>
      <joint name="root" type="free"/>
      <geom name="torso_plate" size="0.07 0.1 0.002" type="box" contype="0" conaffinity="0" friction="0.6" rgba="0.6 0.62 0.66 1"/>
      <site name="torso_centre"/>
      <body name="leg0_link1" pos="0.07 0.1 0" quat="0.92388 0 0 0.382683">
        <inertial pos="0.0458597 0 0" mass="0.0804235" diaginertia="1.03616e-05 2.48882e-05 2.48882e-05"/>
        <joint name="leg0_m1" range="-0.347501 2.79409" armature="0.003" damping="0.30086" limited="true"/>
        <geom name="leg0_link1" size="0.01 0.0262649" pos="0.0262649 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="0" conaffinity="0" rgba="0.7 0.72 0.78 1"/>
        <body name="leg0_link2" pos="0.0525297 0 0">
          <inertial pos="0.0695964 0 0" mass="0.0928785" diaginertia="1.11919e-05 6.76606e-05 6.76606e-05"/>
          <joint name="leg0_m2" range="-3.09086 0.0507295" armature="0.003" damping="0.30086" limited="true"/>
          <geom name="leg0_link2" size="0.01 0.042282" pos="0.042282 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="0" conaffinity="0" rgba="0.7 0.72 0.78 1"/>
          <body name="leg0_link3" pos="0.084564 0 0">
            <inertial pos="0.054252 0 0" mass="0.0846929" diaginertia="1.06462e-05 3.57635e-05 3.57635e-05"/>
            <joint name="leg0_m3" range="-1.28962 1.85197" armature="0.003" damping="0.30086" axis="0 1 0" limited="true"/>
            <geom name="leg0_link3" size="0.01 0.0317552" pos="0.0317552 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="0" conaffinity="0" rgba="0.7 0.72 0.78 1"/>
            <body name="leg0_link4" pos="0.0635105 0 0">
              <inertial pos="0.0233115 0 0" mass="0.018127" diaginertia="1.20847e-06 3.8878e-06 3.8878e-06"/>
              <joint name="leg0_m4" range="-0.804775 2.33682" armature="0.003" damping="0.30086" axis="0 1 0" limited="true"/>
              <geom name="leg0_link4" size="0.01 0.0233115" pos="0.0233115 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="0" conaffinity="0" rgba="0.7 0.72 0.78 1"/>
              <body name="leg0_cup" pos="0.046623 0 0" quat="0.866025 0 -0.5 0">
                <inertial pos="0 0 -0.006" mass="0.0216685" diaginertia="3.03864e-06 3.03864e-06 5.55724e-06"/>
                <joint name="leg0_cup" type="ball" stiffness="0.3" armature="0.0001" damping="0.005"/>
                <geom name="leg0_cup" size="0.022648 0.006" pos="0 0 -0.006" type="cylinder" contype="0" conaffinity="0" friction="0.6" margin="0.0005" rgba="0.15 0.15 0.18 1"/>
                <site name="leg0_cup_face" pos="0 0 -0.012"/>
                <body name="leg0_seal" pos="0 0 -0.01">
                  <inertial pos="0 0 0" mass="0" diaginertia="0 0 0"/>
                  <geom name="leg0_seal" size="0.002" contype="0" conaffinity="0" friction="0.6" margin="0.0005" rgba="0.9 0.3 0.2 1"/>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
      <body name="leg1_link1" pos="-0.07 0.1 0" quat="0.382683 0 0 0.92388">
        <inertial pos="0.0458597 0 0" mass="0.0804235" diaginertia="1.03616e-05 2.48882e-05 2.48882e-05"/>
        <joint name="leg1_m1" range="-2.79409 0.347501" armature="0.003" damping="0.30086" limited="true"/>
        <geom name="leg1_link1" size="0.01 0.0262649" pos="0.0262649 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="0" conaffinity="0" rgba="0.7 0.72 0.78 1"/>
        <body name="leg1_link2" pos="0.0525297 0 0">
          <inertial pos="0.0695964 0 0" mass="0.0928785" diaginertia="1.11919e-05 6.76606e-05 6.76606e-05"/>
          <joint name="leg1_m2" range="-0.0507295 3.09086" armature="0.003" damping="0.30086" limited="true"/>
          <geom name="leg1_link2" size="0.01 0.042282" pos="0.042282 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="0" conaffinity="0" rgba="0.7 0.72 0.78 1"/>
          <body name="leg1_link3" pos="0.084564 0 0">
            <inertial pos="0.054252 0 0" mass="0.0846929" diaginertia="1.06462e-05 3.57635e-05 3.57635e-05"/>
            <joint name="leg1_m3" range="-1.28962 1.85197" armature="0.003" damping="0.30086" axis="0 1 0" limited="true"/>
            <geom name="leg1_link3" size="0.01 0.0317552" pos="0.0317552 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="0" conaffinity="0" rgba="0.7 0.72 0.78 1"/>
            <body name="leg1_link4" pos="0.0635105 0 0">
              <inertial pos="0.0233115 0 0" mass="0.018127" diaginertia="1.20847e-06 3.8878e-06 3.8878e-06"/>
              <joint name="leg1_m4" range="-0.804775 2.33682" armature="0.003" damping="0.30086" axis="0 1 0" limited="true"/>
              <geom name="leg1_link4" size="0.01 0.0233115" pos="0.0233115 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="0" conaffinity="0" rgba="0.7 0.72 0.78 1"/>
              <body name="leg1_cup" pos="0.046623 0 0" quat="0.866025 0 -0.5 0">
                <inertial pos="0 0 -0.006" mass="0.0216685" diaginertia="3.03864e-06 3.03864e-06 5.55724e-06"/>
                <joint name="leg1_cup" type="ball" stiffness="0.3" armature="0.0001" damping="0.005"/>
                <geom name="leg1_cup" size="0.022648 0.006" pos="0 0 -0.006" type="cylinder" contype="0" conaffinity="0" friction="0.6" margin="0.0005" rgba="0.15 0.15 0.18 1"/>
                <site name="leg1_cup_face" pos="0 0 -0.012"/>
                <body name="leg1_seal" pos="0 0 -0.01">
                  <inertial pos="0 0 0" mass="0" diaginertia="0 0 0"/>
                  <geom name="leg1_seal" size="0.002" contype="0" conaffinity="0" friction="0.6" margin="0.0005" rgba="0.9 0.3 0.2 1"/>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
      <body name="leg2_link1" pos="-0.07 -0.1 0" quat="0.382683 0 0 -0.92388">
        <inertial pos="0.0458597 0 0" mass="0.0804235" diaginertia="1.03616e-05 2.48882e-05 2.48882e-05"/>
        <joint name="leg2_m1" range="-0.347501 2.79409" armature="0.003" damping="0.30086" limited="true"/>
        <geom name="leg2_link1" size="0.01 0.0262649" pos="0.0262649 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="0" conaffinity="0" rgba="0.7 0.72 0.78 1"/>
        <body name="leg2_link2" pos="0.0525297 0 0">
          <inertial pos="0.0695964 0 0" mass="0.0928785" diaginertia="1.11919e-05 6.76606e-05 6.76606e-05"/>
          <joint name="leg2_m2" range="-3.09086 0.0507295" armature="0.003" damping="0.30086" limited="true"/>
          <geom name="leg2_link2" size="0.01 0.042282" pos="0.042282 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="0" conaffinity="0" rgba="0.7 0.72 0.78 1"/>
          <body name="leg2_link3" pos="0.084564 0 0">
            <inertial pos="0.054252 0 0" mass="0.0846929" diaginertia="1.06462e-05 3.57635e-05 3.57635e-05"/>
            <joint name="leg2_m3" range="-1.28962 1.85197" armature="0.003" damping="0.30086" axis="0 1 0" limited="true"/>
            <geom name="leg2_link3" size="0.01 0.0317552" pos="0.0317552 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="0" conaffinity="0" rgba="0.7 0.72 0.78 1"/>
            <body name="leg2_link4" pos="0.0635105 0 0">
              <inertial pos="0.0233115 0 0" mass="0.018127" diaginertia="1.20847e-06 3.8878e-06 3.8878e-06"/>
              <joint name="leg2_m4" range="-0.804775 2.33682" armature="0.003" damping="0.30086" axis="0 1 0" limited="true"/>
              <geom name="leg2_link4" size="0.01 0.0233115" pos="0.0233115 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="0" conaffinity="0" rgba="0.7 0.72 0.78 1"/>
              <body name="leg2_cup" pos="0.046623 0 0" quat="0.866025 0 -0.5 0">
                <inertial pos="0 0 -0.006" mass="0.0216685" diaginertia="3.03864e-06 3.03864e-06 5.55724e-06"/>
                <joint name="leg2_cup" type="ball" stiffness="0.3" armature="0.0001" damping="0.005"/>
                <geom name="leg2_cup" size="0.022648 0.006" pos="0 0 -0.006" type="cylinder" contype="0" conaffinity="0" friction="0.6" margin="0.0005" rgba="0.15 0.15 0.18 1"/>
                <site name="leg2_cup_face" pos="0 0 -0.012"/>
                <body name="leg2_seal" pos="0 0 -0.01">
                  <inertial pos="0 0 0" mass="0" diaginertia="0 0 0"/>
                  <geom name="leg2_seal" size="0.002" contype="0" conaffinity="0" friction="0.6" margin="0.0005" rgba="0.9 0.3 0.2 1"/>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
      <body name="leg3_link1" pos="0.07 -0.1 0" quat="0.92388 0 0 -0.382683">
        <inertial pos="0.0458597 0 0" mass="0.0804235" diaginertia="1.03616e-05 2.48882e-05 2.48882e-05"/>
        <joint name="leg3_m1" range="-2.79409 0.347501" armature="0.003" damping="0.30086" limited="true"/>
        <geom name="leg3_link1" size="0.01 0.0262649" pos="0.0262649 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="0" conaffinity="0" rgba="0.7 0.72 0.78 1"/>
        <body name="leg3_link2" pos="0.0525297 0 0">
          <inertial pos="0.0695964 0 0" mass="0.0928785" diaginertia="1.11919e-05 6.76606e-05 6.76606e-05"/>
          <joint name="leg3_m2" range="-0.0507295 3.09086" armature="0.003" damping="0.30086" limited="true"/>
          <geom name="leg3_link2" size="0.01 0.042282" pos="0.042282 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="0" conaffinity="0" rgba="0.7 0.72 0.78 1"/>
          <body name="leg3_link3" pos="0.084564 0 0">
            <inertial pos="0.054252 0 0" mass="0.0846929" diaginertia="1.06462e-05 3.57635e-05 3.57635e-05"/>
            <joint name="leg3_m3" range="-1.28962 1.85197" armature="0.003" damping="0.30086" axis="0 1 0" limited="true"/>
            <geom name="leg3_link3" size="0.01 0.0317552" pos="0.0317552 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="0" conaffinity="0" rgba="0.7 0.72 0.78 1"/>
            <body name="leg3_link4" pos="0.0635105 0 0">
              <inertial pos="0.0233115 0 0" mass="0.018127" diaginertia="1.20847e-06 3.8878e-06 3.8878e-06"/>
              <joint name="leg3_m4" range="-0.804775 2.33682" armature="0.003" damping="0.30086" axis="0 1 0" limited="true"/>
              <geom name="leg3_link4" size="0.01 0.0233115" pos="0.0233115 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="0" conaffinity="0" rgba="0.7 0.72 0.78 1"/>
              <body name="leg3_cup" pos="0.046623 0 0" quat="0.866025 0 -0.5 0">
                <inertial pos="0 0 -0.006" mass="0.0216685" diaginertia="3.03864e-06 3.03864e-06 5.55724e-06"/>
                <joint name="leg3_cup" type="ball" stiffness="0.3" armature="0.0001" damping="0.005"/>
                <geom name="leg3_cup" size="0.022648 0.006" pos="0 0 -0.006" type="cylinder" contype="0" conaffinity="0" friction="0.6" margin="0.0005" rgba="0.15 0.15 0.18 1"/>
                <site name="leg3_cup_face" pos="0 0 -0.012"/>
                <body name="leg3_seal" pos="0 0 -0.01">
                  <inertial pos="0 0 0" mass="0" diaginertia="0 0 0"/>
                  <geom name="leg3_seal" size="0.002" contype="0" conaffinity="0" friction="0.6" margin="0.0005" rgba="0.9 0.3 0.2 1"/>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <general name="leg0_m1" joint="leg0_m1" ctrlrange="-0.347501 2.79409" ctrllimited="true" forcelimited="true" forcerange="-2.1 2.1" input="pos" biastype="affine" gainprm="24.0642" biasprm="0 -24.0642"/>
    <general name="leg0_m2" joint="leg0_m2" ctrlrange="-3.09086 0.0507295" ctrllimited="true" forcelimited="true" forcerange="-2.1 2.1" input="pos" biastype="affine" gainprm="24.0642" biasprm="0 -24.0642"/>
    <general name="leg0_m3" joint="leg0_m3" ctrlrange="-1.28962 1.85197" ctrllimited="true" forcelimited="true" forcerange="-2.1 2.1" input="pos" biastype="affine" gainprm="24.0642" biasprm="0 -24.0642"/>
    <general name="leg0_m4" joint="leg0_m4" ctrlrange="-0.804775 2.33682" ctrllimited="true" forcelimited="true" forcerange="-2.1 2.1" input="pos" biastype="affine" gainprm="24.0642" biasprm="0 -24.0642"/>
    <general name="leg1_m1" joint="leg1_m1" ctrlrange="-2.79409 0.347501" ctrllimited="true" forcelimited="true" forcerange="-2.1 2.1" input="pos" biastype="affine" gainprm="24.0642" biasprm="0 -24.0642"/>
    <general name="leg1_m2" joint="leg1_m2" ctrlrange="-0.0507295 3.09086" ctrllimited="true" forcelimited="true" forcerange="-2.1 2.1" input="pos" biastype="affine" gainprm="24.0642" biasprm="0 -24.0642"/>
    <general name="leg1_m3" joint="leg1_m3" ctrlrange="-1.28962 1.85197" ctrllimited="true" forcelimited="true" forcerange="-2.1 2.1" input="pos" biastype="affine" gainprm="24.0642" biasprm="0 -24.0642"/>
    <general name="leg1_m4" joint="leg1_m4" ctrlrange="-0.804775 2.33682" ctrllimited="true" forcelimited="true" forcerange="-2.1 2.1" input="pos" biastype="affine" gainprm="24.0642" biasprm="0 -24.0642"/>
    <general name="leg2_m1" joint="leg2_m1" ctrlrange="-0.347501 2.79409" ctrllimited="true" forcelimited="true" forcerange="-2.1 2.1" input="pos" biastype="affine" gainprm="24.0642" biasprm="0 -24.0642"/>
    <general name="leg2_m2" joint="leg2_m2" ctrlrange="-3.09086 0.0507295" ctrllimited="true" forcelimited="true" forcerange="-2.1 2.1" input="pos" biastype="affine" gainprm="24.0642" biasprm="0 -24.0642"/>
    <general name="leg2_m3" joint="leg2_m3" ctrlrange="-1.28962 1.85197" ctrllimited="true" forcelimited="true" forcerange="-2.1 2.1" input="pos" biastype="affine" gainprm="24.0642" biasprm="0 -24.0642"/>
    <general name="leg2_m4" joint="leg2_m4" ctrlrange="-0.804775 2.33682" ctrllimited="true" forcelimited="true" forcerange="-2.1 2.1" input="pos" biastype="affine" gainprm="24.0642" biasprm="0 -24.0642"/>
    <general name="leg3_m1" joint="leg3_m1" ctrlrange="-2.79409 0.347501" ctrllimited="true" forcelimited="true" forcerange="-2.1 2.1" input="pos" biastype="affine" gainprm="24.0642" biasprm="0 -24.0642"/>
    <general name="leg3_m2" joint="leg3_m2" ctrlrange="-0.0507295 3.09086" ctrllimited="true" forcelimited="true" forcerange="-2.1 2.1" input="pos" biastype="affine" gainprm="24.0642" biasprm="0 -24.0642"/>
    <general name="leg3_m3" joint="leg3_m3" ctrlrange="-1.28962 1.85197" ctrllimited="true" forcelimited="true" forcerange="-2.1 2.1" input="pos" biastype="affine" gainprm="24.0642" biasprm="0 -24.0642"/>
    <general name="leg3_m4" joint="leg3_m4" ctrlrange="-0.804775 2.33682" ctrllimited="true" forcelimited="true" forcerange="-2.1 2.1" input="pos" biastype="affine" gainprm="24.0642" biasprm="0 -24.0642"/>
    <general name="leg0_suction" body="leg0_seal" ctrlrange="0 1" ctrllimited="true" gainprm="58.0112"/>
    <general name="leg1_suction" body="leg1_seal" ctrlrange="0 1" ctrllimited="true" gainprm="58.0112"/>
    <general name="leg2_suction" body="leg2_seal" ctrlrange="0 1" ctrllimited="true" gainprm="58.0112"/>
    <general name="leg3_suction" body="leg3_seal" ctrlrange="0 1" ctrllimited="true" gainprm="58.0112"/>
  </actuator>

  <keyframe>
    <key name="start" qpos="0 0 0.07 1 0 0 0 1.28782 -1.62418 0.281177 0.766021 1 0 0 0 -0.991403 1.15824 0.281177 0.766021 1 0 0 0 1.28782 -1.62418 0.281177 0.766021 1 0 0 0 -0.991403 1.15824 0.281177 0.766021 1 0 0 0" ctrl="1.28782 -1.62418 0.281177 0.766021 -0.991403 1.15824 0.281177 0.766021 1.28782 -1.62418 0.281177 0.766021 -0.991403 1.15824 0.281177 0.766021 1 1 1 1"/>
  </keyframe>
</mujoco>
