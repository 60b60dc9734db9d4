<!--
  Pioneer 3-DX differential-drive robot with a flat front bumper (pushmpc).

  Dimensions and mass (Adept MobileRobots, "Pioneer 3-DX" datasheet): body 455 mm long x
  381 mm wide x 237 mm high, 9 kg, drive wheel diameter 195 mm, rear caster, max. speed 1.2 m/s,
  max. rotation speed 300 deg/s.  The ground clearance of the body is taken as 60 mm and the caster
  wheel diameter as 75 mm (modelling choices, not datasheet values).

  Conventions: SI units.  The frame of body "base" is the centre of the wheel axle (x forward,
  y left, z up), the point whose pose (x, y, theta) the controller tracks.  At rest the axle is
  one wheel radius above the floor.

  The numbers written here are placeholders, equal to the defaults of
  pushmpc.model.params.RobotParams (body 0.455 m long, 0.381 m wide and 0.237 m high, wheel
  radius 0.0975 m, wheel separation 0.33 m, mass 9 kg, bumper face 0.25 m ahead of the axle,
  bumper 0.40 m wide) and of pushmpc.plants.settings.MujocoSettings (wheel servo gain
  20 N m s/rad, torque limit 20 N m).  pushmpc.plants.mujoco_plant overwrites them all from
  those parameters at load time through mujoco.MjSpec: the chassis box, top plate, caster and
  inertia from RobotParams.body_length / body_width / body_height, and the modelling constants
  that the datasheet does not give (chassis width between the wheels 0.27 m, ground clearance,
  caster and tyre sizes, bumper thickness and height, mass split, centre of mass) from the
  module constants of mujoco_plant.py, so edit those, not this file.  This file stays a valid
  stand-alone model.

  Collision groups (contype / conaffinity bits):
    bit 0 (1): floor contacts.  The floor has contype 1; wheels and caster have conaffinity 1.
    bit 1 (2): pusher contacts.  Bumper and chassis have contype 2, so any geom with
               conaffinity 2 collides with them; scene.xml uses explicit contact pairs instead.
  Geom group 3 holds the collision-only shapes (hidden by default in viewers).

  Mass split (fractions of the total robot mass, a modelling choice): chassis incl. caster 0.88,
  bumper plate 0.02, each drive wheel 0.05.  The chassis centre of mass is 40 mm behind the axle so
  that the rear caster carries some load and the robot does not pitch onto its bumper.

  The bumper floats vertically on a soft slide (+-5 mm, 500 N/m, gravity compensated): with a
  rigid bumper the millimetre-scale pitch and heave of the robot on its soft tyre contacts,
  resisted by the bumper's static friction, locked up to mu_pusher times the push force in
  vertical friction, which left no friction for lateral loads.
-->
<mujoco model="pioneer3dx">
  <default>
    <default class="p3dx">
      <default class="p3dx_visual">
        <geom contype="0" conaffinity="0" group="2" mass="0"/>
      </default>
      <default class="p3dx_wheel">
        <!-- Sphere collision geoms: a cylinder on a plane touches at two rim points and
             under-turns by about 4 % (pushmpc DESIGN.md, section 3). Rubber on floor: mu = 1. -->
        <geom type="sphere" contype="0" conaffinity="1" group="3" condim="3"
              friction="1.0 0.005 0.0001" mass="0"/>
      </default>
    </default>
  </default>

  <worldbody>
    <body name="base" childclass="p3dx" pos="0 0 0.0975">
      <freejoint name="base_free"/>
      <!-- chassis + caster: 0.88 of 9 kg; box inertia of 0.455 x 0.381 x 0.18 m -->
      <inertial pos="-0.04 0 0.0525" mass="7.92" diaginertia="0.11714 0.15801 0.23242"/>

      <!-- Chassis, 455 x 381 x 237 mm overall (datasheet, RobotParams.body_*); the box spans
           60 mm to body_height above the floor, body_length along x (its front cut back to
           20 mm behind the bumper face when that is nearer) and 0.27 m in width between the
           wheels.  It collides with the package only.  The top plate is 27.5 mm shorter than
           the body at each end (visual only). -->
      <geom name="chassis" type="box" size="0.2275 0.135 0.0885" pos="0 0 0.051"
            contype="2" conaffinity="0" group="2" rgba="0.75 0.1 0.1 1" mass="0"/>
      <geom name="top_plate" class="p3dx_visual" type="box" size="0.2 0.13 0.004"
            pos="-0.02 0 0.1435" rgba="0.15 0.15 0.15 1"/>

      <!-- Flat rigid bumper: its front face is bumper_offset ahead of the axle; 0.40 m wide,
           20 mm thick, spanning 10 mm to 100 mm above the floor (low push height, so that the
           package does not tip). -->
      <body name="bumper" gravcomp="1">
        <joint name="bumper_float" type="slide" axis="0 0 1" range="-0.005 0.005"
               stiffness="500" damping="10"/>
        <!-- 0.02 of 9 kg, a solid plate 20 x 400 x 90 mm -->
        <inertial pos="0.24 0 -0.0425" mass="0.18" diaginertia="0.002522 0.0001275 0.002406"/>
        <geom name="bumper" type="box" size="0.01 0.2 0.045" pos="0.24 0 -0.0425"
              contype="2" conaffinity="0" group="2" friction="0.3 0.005 0.0001"
              rgba="0.2 0.2 0.2 1" mass="0"/>
      </body>

      <!-- Rear caster: frictionless single-point contact (condim 1) with priority, so that the
           floor's friction does not apply to it; it touches the body's back end
           (x = -body_length/2 + radius). -->
      <geom name="caster" type="sphere" size="0.0375" pos="-0.19 0 -0.06"
            contype="0" conaffinity="1" condim="1" priority="1" friction="0 0 0"
            group="2" rgba="0.1 0.1 0.1 1" mass="0"/>

      <body name="left_wheel" pos="0 0.165 0">
        <joint name="left_wheel" type="hinge" axis="0 1 0" actuatorfrcrange="-20 20"/>
        <!-- 0.05 of 9 kg; solid disc of radius 0.0975 m and width 47 mm -->
        <inertial pos="0 0 0" mass="0.45" diaginertia="0.001152 0.002139 0.001152"/>
        <geom name="left_wheel" class="p3dx_wheel" size="0.0975"/>
        <geom name="left_wheel_visual" class="p3dx_visual" type="cylinder" size="0.0975 0.0235"
              zaxis="0 1 0" rgba="0.05 0.05 0.05 1"/>
      </body>
      <body name="right_wheel" pos="0 -0.165 0">
        <joint name="right_wheel" type="hinge" axis="0 1 0" actuatorfrcrange="-20 20"/>
        <inertial pos="0 0 0" mass="0.45" diaginertia="0.001152 0.002139 0.001152"/>
        <geom name="right_wheel" class="p3dx_wheel" size="0.0975"/>
        <geom name="right_wheel_visual" class="p3dx_visual" type="cylinder" size="0.0975 0.0235"
              zaxis="0 1 0" rgba="0.05 0.05 0.05 1"/>
      </body>
    </body>
  </worldbody>

  <actuator>
    <!-- Wheel speed servos, a PI controller per wheel like the P3-DX's motor controller: the
         control of both actuators of a wheel is its target angular velocity [rad/s].
         "*_wheel": proportional part, torque kv (target - speed), kv = MujocoSettings.wheel_kv;
         "*_wheel_int": integral part, torque ki (integral of target - wheel angle).  The sum is
         limited to +-MujocoSettings.wheel_torque by the joints' actuatorfrcrange. -->
    <velocity name="left_wheel" joint="left_wheel" kv="20"/>
    <velocity name="right_wheel" joint="right_wheel" kv="20"/>
    <intvelocity name="left_wheel_int" joint="left_wheel" kp="400" kv="0" actrange="-1e9 1e9"/>
    <intvelocity name="right_wheel_int" joint="right_wheel" kp="400" kv="0" actrange="-1e9 1e9"/>
  </actuator>
</mujoco>
