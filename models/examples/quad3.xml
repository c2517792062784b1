<mujoco model="quad3">
  <!--
    quad3: an example open-chain quadruped with three actuated joints per leg (hip abduction,
    hip flexion, knee), 5.8 kg, for gaitjax's bring-your-own-robot path: its Python face is the
    description file quad3.toml beside this file, no gaitjax code.

    Frame: x forward, y left, z up. The four abduction axes (along x) pass through the hips at
    (+-0.18, +-0.08, 0) in the torso frame; a 0.04 m hip link carries the flexion axis outward, so
    each leg swings in the plane y = +-0.12. Thigh and shank are 0.15 m each (maximal reach 0.30 m
    from the flexion axis).

    Angle convention: abduction positive rolls the leg about +x (a left leg outward is negative,
    a right leg outward positive); flexion and knee hinges have axis -y, so a positive angle
    swings a link forward. The hip flexion angle is the thigh's angle from straight down, the knee
    angle the shank's angle relative to the thigh; the knee range [0.1, 2.6] rad keeps the knees
    pointing backward on all four legs. Standing pose (quad3.toml): abduction 0, flexion -0.8411,
    knee 1.6821, which puts each foot 0.20 m straight below its flexion axis.

    Mass: torso 3.2 kg (frame, battery, electronics); per leg hip link 0.20 kg (the flexion and
    knee motors), thigh 0.30 kg, shank 0.10 kg, foot 0.05 kg: 5.8 kg in all.
    Motors: 9:1 geared, 8 N m at the joint (ctrlrange), reflected rotor inertia 2.5e-3 kg m^2
    (armature), viscous damping 0.02 N m s/rad. Actuators are plain torque motors (gear 1): the
    servo's torque is the joint torque.
    Contact: only the four foot spheres (r = 0.02 m) touch the floor, through explicit pairs;
    Coulomb friction 1.0, soft contact solref 0.01 1. Solver settings as models/minitaur.xml.
  -->
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.002" iterations="4" ls_iterations="6" solver="Newton" cone="pyramidal"
          integrator="implicitfast">
    <flag eulerdamp="disable"/>
  </option>

  <default>
    <geom contype="0" conaffinity="0" rgba="0.25 0.25 0.3 1"/>
    <joint type="hinge" armature="2.5e-3" damping="0.02"/>
    <motor ctrlrange="-8 8"/>
    <default class="abd">
      <joint axis="1 0 0" range="-0.6 0.6"/>
    </default>
    <default class="flex">
      <joint axis="0 -1 0" range="-2.2 1.4"/>
    </default>
    <default class="knee">
      <joint axis="0 -1 0" range="0.1 2.6"/>
    </default>
    <default class="hip">
      <geom type="capsule" size="0.025" mass="0.2" rgba="0.4 0.4 0.45 1"/>
    </default>
    <default class="thigh">
      <geom type="capsule" size="0.018" fromto="0 0 0 0 0 -0.15" mass="0.3" rgba="0.55 0.55 0.6 1"/>
    </default>
    <default class="shank">
      <geom type="capsule" size="0.012" fromto="0 0 0 0 0 -0.15" mass="0.1" rgba="0.7 0.7 0.75 1"/>
    </default>
    <default class="foot">
      <geom type="sphere" size="0.02" pos="0 0 -0.15" mass="0.05" condim="3" rgba="0.1 0.1 0.1 1"/>
    </default>
  </default>

  <visual>
    <global offwidth="960" offheight="540"/>
  </visual>

  <asset>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.82 0.84 0.86" rgb2="0.72 0.74 0.76"
             width="512" height="512"/>
    <material name="grid" texture="grid" texrepeat="1 1" texuniform="true"/>
  </asset>

  <worldbody>
    <light pos="0 0 3" dir="0 0 -1" directional="true"/>
    <geom name="floor" type="plane" size="0 0 0.05" material="grid" friction="1.0 0.005 0.0001"
          solref="0.01 1"/>
    <body name="torso" pos="0 0 0.222">
      <freejoint name="root"/>
      <geom name="torso" type="box" size="0.22 0.08 0.04" mass="3.2" rgba="0.2 0.45 0.7 1"/>
      <site name="imu" pos="0 0 0" size="0.01"/>
      <camera name="track" mode="trackcom" pos="0 -1.3 0.35" xyaxes="1 0 0 0 0.25 1"/>
      <!-- FL (fore left): abduction axis through (+0.18, +0.08, 0), leg plane y = +0.12 -->
      <body name="FL_hip" pos="0.18 0.08 0">
        <joint name="FL_abd" class="abd"/>
        <geom class="hip" fromto="0 0 0 0 0.04 0"/>
        <body name="FL_thigh" pos="0 0.04 0">
          <joint name="FL_hip" class="flex"/>
          <geom class="thigh"/>
          <body name="FL_shank" pos="0 0 -0.15">
            <joint name="FL_knee" class="knee"/>
            <geom class="shank"/>
            <geom name="FL_foot" class="foot"/>
            <site name="FL_foot" pos="0 0 -0.15" size="0.005"/>
          </body>
        </body>
      </body>
      <!-- FR (fore right): abduction axis through (+0.18, -0.08, 0), leg plane y = -0.12 -->
      <body name="FR_hip" pos="0.18 -0.08 0">
        <joint name="FR_abd" class="abd"/>
        <geom class="hip" fromto="0 0 0 0 -0.04 0"/>
        <body name="FR_thigh" pos="0 -0.04 0">
          <joint name="FR_hip" class="flex"/>
          <geom class="thigh"/>
          <body name="FR_shank" pos="0 0 -0.15">
            <joint name="FR_knee" class="knee"/>
            <geom class="shank"/>
            <geom name="FR_foot" class="foot"/>
            <site name="FR_foot" pos="0 0 -0.15" size="0.005"/>
          </body>
        </body>
      </body>
      <!-- HL (hind left): abduction axis through (-0.18, +0.08, 0), leg plane y = +0.12 -->
      <body name="HL_hip" pos="-0.18 0.08 0">
        <joint name="HL_abd" class="abd"/>
        <geom class="hip" fromto="0 0 0 0 0.04 0"/>
        <body name="HL_thigh" pos="0 0.04 0">
          <joint name="HL_hip" class="flex"/>
          <geom class="thigh"/>
          <body name="HL_shank" pos="0 0 -0.15">
            <joint name="HL_knee" class="knee"/>
            <geom class="shank"/>
            <geom name="HL_foot" class="foot"/>
            <site name="HL_foot" pos="0 0 -0.15" size="0.005"/>
          </body>
        </body>
      </body>
      <!-- HR (hind right): abduction axis through (-0.18, -0.08, 0), leg plane y = -0.12 -->
      <body name="HR_hip" pos="-0.18 -0.08 0">
        <joint name="HR_abd" class="abd"/>
        <geom class="hip" fromto="0 0 0 0 -0.04 0"/>
        <body name="HR_thigh" pos="0 -0.04 0">
          <joint name="HR_hip" class="flex"/>
          <geom class="thigh"/>
          <body name="HR_shank" pos="0 0 -0.15">
            <joint name="HR_knee" class="knee"/>
            <geom class="shank"/>
            <geom name="HR_foot" class="foot"/>
            <site name="HR_foot" pos="0 0 -0.15" size="0.005"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <contact>
    <pair name="FL_floor" geom1="FL_foot" geom2="floor"/>
    <pair name="FR_floor" geom1="FR_foot" geom2="floor"/>
    <pair name="HL_floor" geom1="HL_foot" geom2="floor"/>
    <pair name="HR_floor" geom1="HR_foot" geom2="floor"/>
  </contact>

  <actuator>
    <motor name="FL_abd" joint="FL_abd"/>
    <motor name="FL_hip" joint="FL_hip"/>
    <motor name="FL_knee" joint="FL_knee"/>
    <motor name="FR_abd" joint="FR_abd"/>
    <motor name="FR_hip" joint="FR_hip"/>
    <motor name="FR_knee" joint="FR_knee"/>
    <motor name="HL_abd" joint="HL_abd"/>
    <motor name="HL_hip" joint="HL_hip"/>
    <motor name="HL_knee" joint="HL_knee"/>
    <motor name="HR_abd" joint="HR_abd"/>
    <motor name="HR_hip" joint="HR_hip"/>
    <motor name="HR_knee" joint="HR_knee"/>
  </actuator>
</mujoco>
