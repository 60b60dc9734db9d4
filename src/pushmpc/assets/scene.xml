<!--
  pushmpc pushing scene: floor, the Pioneer 3-DX of pioneer3dx.xml and the pushed package.

  Values below are placeholders equal to the defaults of pushmpc.model.params.ObjectParams
  (package 0.3 x 0.3 x 0.2 m, 2 kg, mu_ground 0.5, mu_pusher 0.3, uniform pressure) and of
  pushmpc.plants.settings.MujocoSettings (timestep 2 ms, 50 solver and 10 no-slip iterations);
  pushmpc.plants.mujoco_plant.build_model overwrites them from the parameters through
  mujoco.MjSpec at load time.  It also generates the package's floor-friction elements (support
  spheres and their floor pairs, see below), so on its own this file is a valid model of the
  package WITHOUT floor friction.

  Physics choices (pushmpc DESIGN.md, section 3, and measurements in tests/test_mujoco_plant.py):
  * Elliptic friction cones (pyramidal ones are direction dependent, about mu/sqrt(2) on the
    diagonals) and no-slip iterations (no creep under sub-threshold loads).
  * Euler integrator: with "implicitfast" the stiff wheel servo (kv h / I_wheel ~ 19) is
    integrated implicitly after the constraint solve, and the wheels slipped on the floor while
    accelerating (the body ran 0.06 m/s ahead of its wheels); with Euler the wheels roll.
  * The bumper-package contacts are explicit pairs (friction exactly mu_pusher).
  * Package-floor friction is NOT a free MuJoCo contact.  In MuJoCo's convex soft-contact model a
    sliding elliptic contact gets a spurious separating normal force that grows with the slip
    speed (measured: a 2 kg box pushed at 0.2 m/s on a 4-corner foot lost its floor contacts in
    25-80 % of the physics steps, depending on solref); slowing the frictional reference stops
    the hopping but makes kinetic friction viscous (a box coasting from 0.2 m/s slid 0.17 m
    instead of 4 mm).  Instead the package moves on planar joints (x, y, yaw): a floor contact's
    normal direction is then no degree of freedom, its normal force is fixed by the contact's
    reference and regularization alone, and its friction is an exact Coulomb disc (elliptic
    cone, hard through the no-slip iterations).  pushmpc.plants.mujoco_support cuts the
    footprint into about 16 cells of equal weight of the support pressure (object.pressure,
    com_offset, pressure_grid) and generates one small sphere "support{i}" per cell at its
    centre of pressure, with an explicit floor pair "floor_support{i}" (condim 4: sliding and
    torsion, coupled by the elliptic cone; condim 3 for the point loads of "corners"); after
    compiling, the pairs' stiffness and friction are calibrated so that each carries its share
    of mu_ground m g.  The resulting friction follows the exact Coulomb law of the claimed
    pressure within 2 deg and 1 % (README, "Package floor friction"); the package's centre of
    mass sits above the centre of pressure.  Tipping and lifting of the package are not
    modelled.
-->
<mujoco model="pushmpc_scene">
  <include file="pioneer3dx.xml"/>

  <option timestep="0.002" integrator="Euler" cone="elliptic" iterations="50"
          noslip_iterations="10"/>

  <!-- Fixed model statistics, independent of what the code adds (the renderer's clipping planes
       and camera distances scale with the extent). -->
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

    <!-- Package on planar joints (x, y, yaw) about its footprint's centre; the floor supports
         it through the generated support pairs only (see the note above).  Its box collides
         only with the bumper and the chassis (explicit pairs below). -->
    <body name="package" pos="0 0 0.1">
      <joint name="package_x" type="slide" axis="1 0 0"/>
      <joint name="package_y" type="slide" axis="0 1 0"/>
      <joint name="package_yaw" type="hinge" axis="0 0 1"/>
      <!-- 2 kg solid box 0.3 x 0.3 x 0.2 m -->
      <inertial pos="0 0 0" mass="2" diaginertia="0.02167 0.02167 0.03"/>
      <geom name="package_box" type="box" size="0.15 0.15 0.1" contype="0" conaffinity="0"
            condim="3" priority="1" friction="0.3 0.005 0.0001" rgba="0.85 0.6 0.25 1"
            mass="0"/>
      <!-- The support spheres support{i} on the bottom face are generated at load. -->
    </body>
  </worldbody>

  <!-- The bumper-package contacts are explicit pairs: their friction is exactly mu_pusher,
       whatever the other geom's value. -->
  <contact>
    <pair name="bumper_package" geom1="bumper" geom2="package_box" condim="3"
          friction="0.3 0.3 0.005 0.0001 0.0001"/>
    <pair name="chassis_package" geom1="chassis" geom2="package_box" condim="3"
          friction="0.3 0.3 0.005 0.0001 0.0001"/>
  </contact>
</mujoco>
