<!--
  pushmpc pushing scene: floor, the Pioneer 3-DX of pioneer3dx.xml and the pushed package.

  Values below are those of the scenario defaults (package 0.3 x 0.3 x 0.2 m, 2 kg,
  mu_ground 0.5, mu_pusher 0.3, uniform pressure; timestep 2 ms, 50 solver and 10 no-slip
  iterations); pushmpc.plants.mujoco_plant overwrites them from the scenario through mujoco.MjSpec.

  Physics choices (pushmpc DESIGN.md, section 3, and measurements in tests/test_mujoco_plant.py):
  * Elliptic friction cones (pyramidal ones are direction dependent, about mu/sqrt(2) on the
    diagonals) and no-slip iterations (no creep under sub-threshold loads).
  * Euler integrator: with "implicitfast" the stiff wheel servo (kv h / I_wheel ~ 19) is
    integrated implicitly after the constraint solve, and the wheels slipped on the floor while
    accelerating (the body ran 0.06 m/s ahead of its wheels); with Euler the wheels roll.
  * The bumper-package contacts are explicit pairs (friction exactly mu_pusher).
  * Package-floor friction is NOT a MuJoCo contact.  In MuJoCo's convex soft-contact model a
    sliding elliptic contact gets a spurious separating normal force that grows with the slip
    speed (measured: a 2 kg box pushed at 0.2 m/s on a 4-corner foot lost its floor contacts in
    25-80 % of the physics steps, depending on solref); slowing the frictional reference stops
    the hopping but makes kinetic friction viscous (a box coasting from 0.2 m/s slid 0.17 m
    instead of 4 mm).  Instead the package moves on planar joints (x, y, yaw) and its floor
    friction is dry friction (frictionloss) on spatial tendons: 4 support points, each carrying
    m g / 4, times 16 directions (tendons to anchors 1 km away).  The 16 segments of a point sum
    to a 32-gon that approximates its Coulomb disc mu_ground m g / 4 (within -0.3 % / +0.2 % in
    magnitude and +-5.6 deg in direction); the fans of the 4 points are turned by a quarter of the
    spacing against each other, so that in translation the package sees a 128-gon.
    With object.pressure = "uniform" the support points lie at the mean distance
    rho = (1/A) iint |r| dA of the footprint from its centre, so that the pure-torque limit is the
    uniform-pressure value mu m g rho and the pure-force limit mu m g; with "corners" they are the
    footprint's corners.  Tipping and lifting of the package are not modelled.
-->
<mujoco model="pushmpc_scene">
  <include file="pioneer3dx.xml"/>

  <default>
    <default class="support_friction">
      <tendon frictionloss="0.240773" group="5" width="0.001" rgba="0 0 0 0"/>
    </default>
  </default>

  <option timestep="0.002" integrator="Euler" cone="elliptic" iterations="50"
          noslip_iterations="10"/>

  <!-- Fixed model statistics: the far friction anchors would otherwise make the model 2 km wide
       and push the renderer's near clipping plane (0.01 extent) to 20 m. -->
  <statistic center="0 0 0" extent="5" meansize="0.1"/>

  <visual>
    <global offwidth="1920" offheight="1080"/>
    <quality shadowsize="0"/>
    <headlight ambient="0.45 0.45 0.45" diffuse="0.6 0.6 0.6" specular="0 0 0"/>
  </visual>

  <asset>
    <texture name="grid" type="2d" builtin="checker" width="512" height="512"
             rgb1="0.82 0.82 0.80" rgb2="0.70 0.70 0.68"/>
    <material name="floor" texture="grid" texrepeat="2 2" texuniform="true" reflectance="0"/>
  </asset>

  <worldbody>
    <!-- Floor: friction 1 for the rubber wheels; the caster overrides it (priority). -->
    <geom name="floor" type="plane" size="0 0 0.05" material="floor" contype="1"
          conaffinity="0" condim="3" friction="1.0 0.005 0.0001"/>
    <light name="sun" pos="0 0 5" dir="0 0 -1" directional="true" castshadow="false"
           diffuse="0.4 0.4 0.4"/>
    <!-- Fixed top-down overview, 6 m above the origin (about 5 m x 3.7 m visible at 4:3). -->
    <camera name="overview" pos="0 0 6" xyaxes="1 0 0 0 1 0" fovy="35"/>

    <!-- Package on planar joints (x, y, yaw) about its centre of mass; the floor supports it
         without a contact (see the note above).  Its box collides only with the bumper and the
         chassis (explicit pairs below). -->
    <body name="package" pos="0 0 0.1">
      <joint name="package_x" type="slide" axis="1 0 0"/>
      <joint name="package_y" type="slide" axis="0 1 0"/>
      <joint name="package_yaw" type="hinge" axis="0 0 1"/>
      <!-- 2 kg solid box 0.3 x 0.3 x 0.2 m -->
      <inertial pos="0 0 0" mass="2" diaginertia="0.02167 0.02167 0.03"/>
      <geom name="package_box" type="box" size="0.15 0.15 0.1" contype="0" conaffinity="0"
            condim="3" priority="1" friction="0.3 0.005 0.0001" rgba="0.85 0.6 0.25 1"
            mass="0"/>
      <!-- Support points on the bottom face: uniform pressure, square of side a = 0.3 m:
           corner radius 0.3826 a, i.e. half-sides 0.3826 a / sqrt(2) = 0.081168 m. -->
      <site name="support0" pos="0.081168 0.081168 -0.1" size="0.01" group="3" rgba="0.2 0.6 0.9 1"/>
      <site name="support1" pos="-0.081168 0.081168 -0.1" size="0.01" group="3" rgba="0.2 0.6 0.9 1"/>
      <site name="support2" pos="-0.081168 -0.081168 -0.1" size="0.01" group="3" rgba="0.2 0.6 0.9 1"/>
      <site name="support3" pos="0.081168 -0.081168 -0.1" size="0.01" group="3" rgba="0.2 0.6 0.9 1"/>
    </body>
    <!-- Far anchors (1 km) that give each friction tendon of support point i a fixed world
         direction (k + i/4) * 180/16 deg, k = 0..15. -->
    <site name="anchor0_0" pos="1000.000000 0.000000 0" group="5"/>
    <site name="anchor0_1" pos="980.785280 195.090322 0" group="5"/>
    <site name="anchor0_2" pos="923.879533 382.683432 0" group="5"/>
    <site name="anchor0_3" pos="831.469612 555.570233 0" group="5"/>
    <site name="anchor0_4" pos="707.106781 707.106781 0" group="5"/>
    <site name="anchor0_5" pos="555.570233 831.469612 0" group="5"/>
    <site name="anchor0_6" pos="382.683432 923.879533 0" group="5"/>
    <site name="anchor0_7" pos="195.090322 980.785280 0" group="5"/>
    <site name="anchor0_8" pos="0.000000 1000.000000 0" group="5"/>
    <site name="anchor0_9" pos="-195.090322 980.785280 0" group="5"/>
    <site name="anchor0_10" pos="-382.683432 923.879533 0" group="5"/>
    <site name="anchor0_11" pos="-555.570233 831.469612 0" group="5"/>
    <site name="anchor0_12" pos="-707.106781 707.106781 0" group="5"/>
    <site name="anchor0_13" pos="-831.469612 555.570233 0" group="5"/>
    <site name="anchor0_14" pos="-923.879533 382.683432 0" group="5"/>
    <site name="anchor0_15" pos="-980.785280 195.090322 0" group="5"/>
    <site name="anchor1_0" pos="998.795456 49.067674 0" group="5"/>
    <site name="anchor1_1" pos="970.031253 242.980180 0" group="5"/>
    <site name="anchor1_2" pos="903.989293 427.555093 0" group="5"/>
    <site name="anchor1_3" pos="803.207531 595.699304 0" group="5"/>
    <site name="anchor1_4" pos="671.558955 740.951125 0" group="5"/>
    <site name="anchor1_5" pos="514.102744 857.728610 0" group="5"/>
    <site name="anchor1_6" pos="336.889853 941.544065 0" group="5"/>
    <site name="anchor1_7" pos="146.730474 989.176510 0" group="5"/>
    <site name="anchor1_8" pos="-49.067674 998.795456 0" group="5"/>
    <site name="anchor1_9" pos="-242.980180 970.031253 0" group="5"/>
    <site name="anchor1_10" pos="-427.555093 903.989293 0" group="5"/>
    <site name="anchor1_11" pos="-595.699304 803.207531 0" group="5"/>
    <site name="anchor1_12" pos="-740.951125 671.558955 0" group="5"/>
    <site name="anchor1_13" pos="-857.728610 514.102744 0" group="5"/>
    <site name="anchor1_14" pos="-941.544065 336.889853 0" group="5"/>
    <site name="anchor1_15" pos="-989.176510 146.730474 0" group="5"/>
    <site name="anchor2_0" pos="995.184727 98.017140 0" group="5"/>
    <site name="anchor2_1" pos="956.940336 290.284677 0" group="5"/>
    <site name="anchor2_2" pos="881.921264 471.396737 0" group="5"/>
    <site name="anchor2_3" pos="773.010453 634.393284 0" group="5"/>
    <site name="anchor2_4" pos="634.393284 773.010453 0" group="5"/>
    <site name="anchor2_5" pos="471.396737 881.921264 0" group="5"/>
    <site name="anchor2_6" pos="290.284677 956.940336 0" group="5"/>
    <site name="anchor2_7" pos="98.017140 995.184727 0" group="5"/>
    <site name="anchor2_8" pos="-98.017140 995.184727 0" group="5"/>
    <site name="anchor2_9" pos="-290.284677 956.940336 0" group="5"/>
    <site name="anchor2_10" pos="-471.396737 881.921264 0" group="5"/>
    <site name="anchor2_11" pos="-634.393284 773.010453 0" group="5"/>
    <site name="anchor2_12" pos="-773.010453 634.393284 0" group="5"/>
    <site name="anchor2_13" pos="-881.921264 471.396737 0" group="5"/>
    <site name="anchor2_14" pos="-956.940336 290.284677 0" group="5"/>
    <site name="anchor2_15" pos="-995.184727 98.017140 0" group="5"/>
    <site name="anchor3_0" pos="989.176510 146.730474 0" group="5"/>
    <site name="anchor3_1" pos="941.544065 336.889853 0" group="5"/>
    <site name="anchor3_2" pos="857.728610 514.102744 0" group="5"/>
    <site name="anchor3_3" pos="740.951125 671.558955 0" group="5"/>
    <site name="anchor3_4" pos="595.699304 803.207531 0" group="5"/>
    <site name="anchor3_5" pos="427.555093 903.989293 0" group="5"/>
    <site name="anchor3_6" pos="242.980180 970.031253 0" group="5"/>
    <site name="anchor3_7" pos="49.067674 998.795456 0" group="5"/>
    <site name="anchor3_8" pos="-146.730474 989.176510 0" group="5"/>
    <site name="anchor3_9" pos="-336.889853 941.544065 0" group="5"/>
    <site name="anchor3_10" pos="-514.102744 857.728610 0" group="5"/>
    <site name="anchor3_11" pos="-671.558955 740.951125 0" group="5"/>
    <site name="anchor3_12" pos="-803.207531 595.699304 0" group="5"/>
    <site name="anchor3_13" pos="-903.989293 427.555093 0" group="5"/>
    <site name="anchor3_14" pos="-970.031253 242.980180 0" group="5"/>
    <site name="anchor3_15" pos="-998.795456 49.067674 0" group="5"/>
  </worldbody>

  <!-- The bumper-package contacts are explicit pairs: their friction is exactly mu_pusher,
       whatever the other geom's value. -->
  <contact>
    <pair name="bumper_package" geom1="bumper" geom2="package_box" condim="3"
          friction="0.3 0.3 0.005 0.0001 0.0001"/>
    <pair name="chassis_package" geom1="chassis" geom2="package_box" condim="3"
          friction="0.3 0.3 0.005 0.0001 0.0001"/>
  </contact>

  <!-- Floor friction of the package: 4 support points x 16 directions of dry friction.
       frictionloss per tendon = mu_ground (m g / 4) pi / (2 * 16) = 0.240773 N for the defaults. -->
  <tendon>
    <spatial name="friction0_0" class="support_friction"><site site="anchor0_0"/><site site="support0"/></spatial>
    <spatial name="friction0_1" class="support_friction"><site site="anchor0_1"/><site site="support0"/></spatial>
    <spatial name="friction0_2" class="support_friction"><site site="anchor0_2"/><site site="support0"/></spatial>
    <spatial name="friction0_3" class="support_friction"><site site="anchor0_3"/><site site="support0"/></spatial>
    <spatial name="friction0_4" class="support_friction"><site site="anchor0_4"/><site site="support0"/></spatial>
    <spatial name="friction0_5" class="support_friction"><site site="anchor0_5"/><site site="support0"/></spatial>
    <spatial name="friction0_6" class="support_friction"><site site="anchor0_6"/><site site="support0"/></spatial>
    <spatial name="friction0_7" class="support_friction"><site site="anchor0_7"/><site site="support0"/></spatial>
    <spatial name="friction0_8" class="support_friction"><site site="anchor0_8"/><site site="support0"/></spatial>
    <spatial name="friction0_9" class="support_friction"><site site="anchor0_9"/><site site="support0"/></spatial>
    <spatial name="friction0_10" class="support_friction"><site site="anchor0_10"/><site site="support0"/></spatial>
    <spatial name="friction0_11" class="support_friction"><site site="anchor0_11"/><site site="support0"/></spatial>
    <spatial name="friction0_12" class="support_friction"><site site="anchor0_12"/><site site="support0"/></spatial>
    <spatial name="friction0_13" class="support_friction"><site site="anchor0_13"/><site site="support0"/></spatial>
    <spatial name="friction0_14" class="support_friction"><site site="anchor0_14"/><site site="support0"/></spatial>
    <spatial name="friction0_15" class="support_friction"><site site="anchor0_15"/><site site="support0"/></spatial>
    <spatial name="friction1_0" class="support_friction"><site site="anchor1_0"/><site site="support1"/></spatial>
    <spatial name="friction1_1" class="support_friction"><site site="anchor1_1"/><site site="support1"/></spatial>
    <spatial name="friction1_2" class="support_friction"><site site="anchor1_2"/><site site="support1"/></spatial>
    <spatial name="friction1_3" class="support_friction"><site site="anchor1_3"/><site site="support1"/></spatial>
    <spatial name="friction1_4" class="support_friction"><site site="anchor1_4"/><site site="support1"/></spatial>
    <spatial name="friction1_5" class="support_friction"><site site="anchor1_5"/><site site="support1"/></spatial>
    <spatial name="friction1_6" class="support_friction"><site site="anchor1_6"/><site site="support1"/></spatial>
    <spatial name="friction1_7" class="support_friction"><site site="anchor1_7"/><site site="support1"/></spatial>
    <spatial name="friction1_8" class="support_friction"><site site="anchor1_8"/><site site="support1"/></spatial>
    <spatial name="friction1_9" class="support_friction"><site site="anchor1_9"/><site site="support1"/></spatial>
    <spatial name="friction1_10" class="support_friction"><site site="anchor1_10"/><site site="support1"/></spatial>
    <spatial name="friction1_11" class="support_friction"><site site="anchor1_11"/><site site="support1"/></spatial>
    <spatial name="friction1_12" class="support_friction"><site site="anchor1_12"/><site site="support1"/></spatial>
    <spatial name="friction1_13" class="support_friction"><site site="anchor1_13"/><site site="support1"/></spatial>
    <spatial name="friction1_14" class="support_friction"><site site="anchor1_14"/><site site="support1"/></spatial>
    <spatial name="friction1_15" class="support_friction"><site site="anchor1_15"/><site site="support1"/></spatial>
    <spatial name="friction2_0" class="support_friction"><site site="anchor2_0"/><site site="support2"/></spatial>
    <spatial name="friction2_1" class="support_friction"><site site="anchor2_1"/><site site="support2"/></spatial>
    <spatial name="friction2_2" class="support_friction"><site site="anchor2_2"/><site site="support2"/></spatial>
    <spatial name="friction2_3" class="support_friction"><site site="anchor2_3"/><site site="support2"/></spatial>
    <spatial name="friction2_4" class="support_friction"><site site="anchor2_4"/><site site="support2"/></spatial>
    <spatial name="friction2_5" class="support_friction"><site site="anchor2_5"/><site site="support2"/></spatial>
    <spatial name="friction2_6" class="support_friction"><site site="anchor2_6"/><site site="support2"/></spatial>
    <spatial name="friction2_7" class="support_friction"><site site="anchor2_7"/><site site="support2"/></spatial>
    <spatial name="friction2_8" class="support_friction"><site site="anchor2_8"/><site site="support2"/></spatial>
    <spatial name="friction2_9" class="support_friction"><site site="anchor2_9"/><site site="support2"/></spatial>
    <spatial name="friction2_10" class="support_friction"><site site="anchor2_10"/><site site="support2"/></spatial>
    <spatial name="friction2_11" class="support_friction"><site site="anchor2_11"/><site site="support2"/></spatial>
    <spatial name="friction2_12" class="support_friction"><site site="anchor2_12"/><site site="support2"/></spatial>
    <spatial name="friction2_13" class="support_friction"><site site="anchor2_13"/><site site="support2"/></spatial>
    <spatial name="friction2_14" class="support_friction"><site site="anchor2_14"/><site site="support2"/></spatial>
    <spatial name="friction2_15" class="support_friction"><site site="anchor2_15"/><site site="support2"/></spatial>
    <spatial name="friction3_0" class="support_friction"><site site="anchor3_0"/><site site="support3"/></spatial>
    <spatial name="friction3_1" class="support_friction"><site site="anchor3_1"/><site site="support3"/></spatial>
    <spatial name="friction3_2" class="support_friction"><site site="anchor3_2"/><site site="support3"/></spatial>
    <spatial name="friction3_3" class="support_friction"><site site="anchor3_3"/><site site="support3"/></spatial>
    <spatial name="friction3_4" class="support_friction"><site site="anchor3_4"/><site site="support3"/></spatial>
    <spatial name="friction3_5" class="support_friction"><site site="anchor3_5"/><site site="support3"/></spatial>
    <spatial name="friction3_6" class="support_friction"><site site="anchor3_6"/><site site="support3"/></spatial>
    <spatial name="friction3_7" class="support_friction"><site site="anchor3_7"/><site site="support3"/></spatial>
    <spatial name="friction3_8" class="support_friction"><site site="anchor3_8"/><site site="support3"/></spatial>
    <spatial name="friction3_9" class="support_friction"><site site="anchor3_9"/><site site="support3"/></spatial>
    <spatial name="friction3_10" class="support_friction"><site site="anchor3_10"/><site site="support3"/></spatial>
    <spatial name="friction3_11" class="support_friction"><site site="anchor3_11"/><site site="support3"/></spatial>
    <spatial name="friction3_12" class="support_friction"><site site="anchor3_12"/><site site="support3"/></spatial>
    <spatial name="friction3_13" class="support_friction"><site site="anchor3_13"/><site site="support3"/></spatial>
    <spatial name="friction3_14" class="support_friction"><site site="anchor3_14"/><site site="support3"/></spatial>
    <spatial name="friction3_15" class="support_friction"><site site="anchor3_15"/><site site="support3"/></spatial>
  </tendon>
</mujoco>
