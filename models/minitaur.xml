<mujoco model="minitaur">
  <!--
    A Minitaur-like quadruped (8 DOF, direct drive), after the Ghost Robotics Minitaur described in
    "Studying Quadrupedal Gaits in Simulation", section I-C and II-C.

    Each leg is a real closed-chain symmetric five-bar linkage: two coaxial hip motors (motor1 drives
    the front upper link, motor2 the rear one), each upper link (0.10 m) carries a lower link
    (0.20 m) on a passive knee, and the two lower links are pinned together at the foot by a
    `connect` equality. Maximal leg extension is 0.30 m (both chains straight).

    Angle convention (all hinges have axis -y, so a positive angle swings a link forward, +x):
    a motor angle is the upper link's angle from straight down; a knee angle is the lower link's
    angle relative to its upper link. The reference configuration qpos0 (all angles zero) has both
    chains hanging straight down with coincident ends, which is where MuJoCo computes the second
    connect anchor; a standing pose must therefore satisfy the loop closure, which
    gaitjax.robots.minitaur.leg_ik provides (keyframe "stand" below was made by it).

    Mass: 6.36 kg in all. The torso (5.08 kg) is laid out like the real robot's: a chassis box of
    3.08 kg (frame, battery, electronics) and the eight motors as 0.25 kg discs (T-Motor U8 class,
    87 mm across) on the hip axes, two per hip inside its leg plane, as in the open Minitaur
    description of Tan et al. (2018, "Sim-to-Real: Learning Agile Locomotion For Quadruped Robots":
    3 kg chassis, 0.25 kg motors at the hips). With the motors at the hips the torso's pitch inertia
    is 0.117 kg m^2, not the 0.070 of a uniform box of the same mass: the pitch dynamics of bounds
    depend on it. Each leg 0.32 kg (two upper links 0.06 kg, two lower links 0.08 kg, foot 0.04 kg).
    Motors: torque limit 3.5 N m (ctrlrange of the motor actuators; the motor model adds the 16 V
    supply's back-EMF bound, gaitjax.robots.minitaur), rotor inertia 1.5e-4 kg m^2 (armature),
    joint friction 0.02 N m (frictionloss) and viscous damping 0.005 N m s/rad.
    Contact: the four foot spheres (r = 0.02 m) and four spheres at the torso's bottom corners
    (r = 0.01 m, torso-floor contact) touch the floor, through explicit pairs; soft contact
    with time constant 0.02 s and damping ratio 1 (the pairs' own solref, MuJoCo's default: the
    floor geom's solref 0.01 1 below does not reach explicit pairs; every calibration and map so
    far ran with 0.02 s, gaitjax/studies/MINITAUR.md). MuJoCo has one friction coefficient per pair; the robot's per-tick physics sets
    the feet's each tick from their slip speed, static 1.0 / dynamic 0.8 (gaitjax.robots.minitaur,
    (Q1)); the torso corners keep 0.8.
  -->
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.002" iterations="4" ls_iterations="6" solver="Newton" cone="pyramidal"
          integrator="implicitfast">
    <flag eulerdamp="disable"/>
  </option>

  <default>
    <geom contype="0" conaffinity="0" rgba="0.25 0.25 0.3 1"/>
    <default class="motor">
      <joint type="hinge" axis="0 -1 0" armature="1.5e-4" damping="0.005" frictionloss="0.02"/>
      <motor ctrlrange="-3.5 3.5"/>
    </default>
    <default class="knee">
      <joint type="hinge" axis="0 -1 0" armature="2e-5" damping="0.002"/>
    </default>
    <default class="upper">
      <geom type="capsule" size="0.012" fromto="0 0 0 0 0 -0.1" mass="0.06" rgba="0.55 0.55 0.6 1"/>
    </default>
    <default class="lower">
      <geom type="capsule" size="0.008" fromto="0 0 0 0 0 -0.2" mass="0.08" rgba="0.7 0.7 0.75 1"/>
    </default>
    <default class="foot">
      <geom type="sphere" size="0.02" pos="0 0 -0.2" mass="0.04" condim="3" rgba="0.1 0.1 0.1 1"/>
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
    <body name="torso" pos="0 0 0.24">
      <freejoint name="root"/>
      <geom name="torso" type="box" size="0.2 0.08 0.04" mass="3.08" rgba="0.85 0.35 0.15 1"/>
      <!-- the eight motors on the hip axes (y = +-0.13 is the leg plane; the discs sit inside it) -->
      <geom name="FL_motors" type="cylinder" size="0.0435 0.026" pos="0.19 0.09 0" euler="1.5708 0 0" mass="0.5" rgba="0.9 0.9 0.92 1"/>
      <geom name="FR_motors" type="cylinder" size="0.0435 0.026" pos="0.19 -0.09 0" euler="1.5708 0 0" mass="0.5" rgba="0.9 0.9 0.92 1"/>
      <geom name="HL_motors" type="cylinder" size="0.0435 0.026" pos="-0.19 0.09 0" euler="1.5708 0 0" mass="0.5" rgba="0.9 0.9 0.92 1"/>
      <geom name="HR_motors" type="cylinder" size="0.0435 0.026" pos="-0.19 -0.09 0" euler="1.5708 0 0" mass="0.5" rgba="0.9 0.9 0.92 1"/>
      <!-- torso-floor contact: spheres at the bottom corners of the chassis -->
      <geom name="torso_FL" type="sphere" size="0.01" pos="0.2 0.08 -0.035" mass="0" rgba="0.3 0.3 0.3 1"/>
      <geom name="torso_FR" type="sphere" size="0.01" pos="0.2 -0.08 -0.035" mass="0" rgba="0.3 0.3 0.3 1"/>
      <geom name="torso_HL" type="sphere" size="0.01" pos="-0.2 0.08 -0.035" mass="0" rgba="0.3 0.3 0.3 1"/>
      <geom name="torso_HR" type="sphere" size="0.01" pos="-0.2 -0.08 -0.035" mass="0" rgba="0.3 0.3 0.3 1"/>
      <site name="imu" pos="0 0 0" size="0.01"/>
      <camera name="track" mode="trackcom" pos="0 -1.3 0.35" xyaxes="1 0 0 0 0.25 1"/>
      <!-- FL: symmetric five-bar in the plane y=+0.13; both motors on the axis at the hip -->
      <body name="FL_upper1" pos="0.19 0.13 0">
        <joint name="FL_motor1" class="motor"/>
        <geom class="upper"/>
        <body name="FL_lower1" pos="0 0 -0.1">
          <joint name="FL_knee1" class="knee"/>
          <geom class="lower"/>
          <geom name="FL_foot" class="foot"/>
          <site name="FL_foot" pos="0 0 -0.2" size="0.005"/>
        </body>
      </body>
      <body name="FL_upper2" pos="0.19 0.13 0">
        <joint name="FL_motor2" class="motor"/>
        <geom class="upper"/>
        <body name="FL_lower2" pos="0 0 -0.1">
          <joint name="FL_knee2" class="knee"/>
          <geom class="lower"/>
        </body>
      </body>
      <!-- FR: symmetric five-bar in the plane y=-0.13; both motors on the axis at the hip -->
      <body name="FR_upper1" pos="0.19 -0.13 0">
        <joint name="FR_motor1" class="motor"/>
        <geom class="upper"/>
        <body name="FR_lower1" pos="0 0 -0.1">
          <joint name="FR_knee1" class="knee"/>
          <geom class="lower"/>
          <geom name="FR_foot" class="foot"/>
          <site name="FR_foot" pos="0 0 -0.2" size="0.005"/>
        </body>
      </body>
      <body name="FR_upper2" pos="0.19 -0.13 0">
        <joint name="FR_motor2" class="motor"/>
        <geom class="upper"/>
        <body name="FR_lower2" pos="0 0 -0.1">
          <joint name="FR_knee2" class="knee"/>
          <geom class="lower"/>
        </body>
      </body>
      <!-- HL: symmetric five-bar in the plane y=+0.13; both motors on the axis at the hip -->
      <body name="HL_upper1" pos="-0.19 0.13 0">
        <joint name="HL_motor1" class="motor"/>
        <geom class="upper"/>
        <body name="HL_lower1" pos="0 0 -0.1">
          <joint name="HL_knee1" class="knee"/>
          <geom class="lower"/>
          <geom name="HL_foot" class="foot"/>
          <site name="HL_foot" pos="0 0 -0.2" size="0.005"/>
        </body>
      </body>
      <body name="HL_upper2" pos="-0.19 0.13 0">
        <joint name="HL_motor2" class="motor"/>
        <geom class="upper"/>
        <body name="HL_lower2" pos="0 0 -0.1">
          <joint name="HL_knee2" class="knee"/>
          <geom class="lower"/>
        </body>
      </body>
      <!-- HR: symmetric five-bar in the plane y=-0.13; both motors on the axis at the hip -->
      <body name="HR_upper1" pos="-0.19 -0.13 0">
        <joint name="HR_motor1" class="motor"/>
        <geom class="upper"/>
        <body name="HR_lower1" pos="0 0 -0.1">
          <joint name="HR_knee1" class="knee"/>
          <geom class="lower"/>
          <geom name="HR_foot" class="foot"/>
          <site name="HR_foot" pos="0 0 -0.2" size="0.005"/>
        </body>
      </body>
      <body name="HR_upper2" pos="-0.19 -0.13 0">
        <joint name="HR_motor2" class="motor"/>
        <geom class="upper"/>
        <body name="HR_lower2" pos="0 0 -0.1">
          <joint name="HR_knee2" class="knee"/>
          <geom class="lower"/>
        </body>
      </body>
    </body>
  </worldbody>

  <contact>
    <pair name="FL_floor" geom1="FL_foot" geom2="floor"/>
    <pair name="FR_floor" geom1="FR_foot" geom2="floor"/>
    <pair name="HL_floor" geom1="HL_foot" geom2="floor"/>
    <pair name="HR_floor" geom1="HR_foot" geom2="floor"/>
    <pair name="torso_FL_floor" geom1="torso_FL" geom2="floor" friction="0.8 0.8 0.005 0.0001 0.0001"/>
    <pair name="torso_FR_floor" geom1="torso_FR" geom2="floor" friction="0.8 0.8 0.005 0.0001 0.0001"/>
    <pair name="torso_HL_floor" geom1="torso_HL" geom2="floor" friction="0.8 0.8 0.005 0.0001 0.0001"/>
    <pair name="torso_HR_floor" geom1="torso_HR" geom2="floor" friction="0.8 0.8 0.005 0.0001 0.0001"/>
  </contact>

  <equality>
    <connect name="FL_loop" body1="FL_lower2" body2="FL_lower1" anchor="0 0 -0.2"/>
    <connect name="FR_loop" body1="FR_lower2" body2="FR_lower1" anchor="0 0 -0.2"/>
    <connect name="HL_loop" body1="HL_lower2" body2="HL_lower1" anchor="0 0 -0.2"/>
    <connect name="HR_loop" body1="HR_lower2" body2="HR_lower1" anchor="0 0 -0.2"/>
  </equality>

  <actuator>
    <motor name="FL_motor1" joint="FL_motor1" class="motor"/>
    <motor name="FL_motor2" joint="FL_motor2" class="motor"/>
    <motor name="FR_motor1" joint="FR_motor1" class="motor"/>
    <motor name="FR_motor2" joint="FR_motor2" class="motor"/>
    <motor name="HL_motor1" joint="HL_motor1" class="motor"/>
    <motor name="HL_motor2" joint="HL_motor2" class="motor"/>
    <motor name="HR_motor1" joint="HR_motor1" class="motor"/>
    <motor name="HR_motor2" joint="HR_motor2" class="motor"/>
  </actuator>
</mujoco>
