<!--
  KUKA LWR4+ (7-DoF), written for rfp-sim.

  Sources of the numbers (facts, not copied model files):
  * Kinematics: the LWR4+ Denavit-Hartenberg lengths d1 = 0.3105 m (base to joint 2),
    d3 = 0.4 m, d5 = 0.39 m, d7 = 0.078 m (flange), as published in KUKA's LWR4+ specification
    and used by Gaz, Flacco, De Luca, "Identifying the dynamic model used by the KUKA LWR: a
    reverse engineering approach", ICRA 2014.
  * Joint ranges ±170° (A1, A3, A5, A7) and ±120° (A2, A4, A6); torque limits 176, 176, 100,
    100, 100, 38, 38 N·m; velocity limits 110, 110, 128, 128, 204, 184, 184 °/s: KUKA LWR4+
    specification (the values the rfp-sim issue tracker lists).
  * Masses and inertias: DOCUMENTED ESTIMATE. KUKA has not published the link inertials and
    the identification of Gaz et al. (2014) gives base (regrouped) parameters, not per-link
    ones. The arm weighs 16 kg (KUKA datasheet); it is split as base 2.0 kg, links 1-4 2.6 kg
    each, link 5 1.7 kg, link 6 1.6 kg, link 7 0.3 kg. Each link is taken as a solid cylinder of
    radius 0.06 m over its segment, I_axis = m r^2 / 2, I_perp = m (3 r^2 + L^2) / 12, with its
    centre of mass slightly off the axis toward the next joint's housing. The bundled variant
    kuka_lwr4_isir (kuka_lwr4_isir.toml) is this model with CAD-derived link inertials instead.

  Conventions: at q = 0 every body frame is aligned with the world frame and the arm points
  straight up; joint axes are z, y, z, -y, z, y, z. No damping, friction or armature, so
  MuJoCo, Pinocchio and adam describe the same rigid-body dynamics. Collisions are off: the
  whiteboard task is a kinematic constraint of the planner, not a contact.
-->
<mujoco model="kuka_lwr4">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.001" gravity="0 0 -9.81"/>
  <default>
    <joint type="hinge" damping="0" armature="0" frictionloss="0"/>
    <geom type="capsule" contype="0" conaffinity="0" rgba="1.0 0.45 0.05 1"/>
    <motor ctrllimited="true" gear="1"/>
  </default>
  <custom>
    <!-- joint velocity limits [rad/s]: 110, 110, 128, 128, 204, 184, 184 deg/s -->
    <numeric name="v_max" data="1.9198622 1.9198622 2.2340214 2.2340214 3.5604717 3.2114058 3.2114058"/>
  </custom>
  <worldbody>
    <body name="base" pos="0 0 0">
      <inertial pos="0 0 0.055" mass="2.0" diaginertia="0.0038 0.0038 0.0036"/>
      <geom type="cylinder" size="0.07 0.055" pos="0 0 0.055" rgba="0.3 0.3 0.3 1"/>
      <body name="link1" pos="0 0 0.11">
        <joint name="a1" axis="0 0 1" range="-2.9670597 2.9670597"/>
        <inertial pos="0 -0.01 0.12" mass="2.6" diaginertia="0.0110 0.0110 0.0047"/>
        <geom size="0.06" fromto="0 0 0.02 0 0 0.2005"/>
        <body name="link2" pos="0 0 0.2005">
          <joint name="a2" axis="0 1 0" range="-2.0943951 2.0943951"/>
          <inertial pos="0 0.01 0.08" mass="2.6" diaginertia="0.0110 0.0110 0.0047"/>
          <geom size="0.06" fromto="0 0 0 0 0 0.2"/>
          <body name="link3" pos="0 0 0.2">
            <joint name="a3" axis="0 0 1" range="-2.9670597 2.9670597"/>
            <inertial pos="0 0.01 0.12" mass="2.6" diaginertia="0.0110 0.0110 0.0047"/>
            <geom size="0.06" fromto="0 0 0 0 0 0.2"/>
            <body name="link4" pos="0 0 0.2">
              <joint name="a4" axis="0 -1 0" range="-2.0943951 2.0943951"/>
              <inertial pos="0 -0.01 0.08" mass="2.6" diaginertia="0.0110 0.0110 0.0047"/>
              <geom size="0.055" fromto="0 0 0 0 0 0.2"/>
              <body name="link5" pos="0 0 0.2">
                <joint name="a5" axis="0 0 1" range="-2.9670597 2.9670597"/>
                <inertial pos="0 0.01 0.11" mass="1.7" diaginertia="0.0066 0.0066 0.0031"/>
                <geom size="0.05" fromto="0 0 0 0 0 0.19"/>
                <body name="link6" pos="0 0 0.19">
                  <joint name="a6" axis="0 1 0" range="-2.0943951 2.0943951"/>
                  <inertial pos="0 0 0.0" mass="1.6" diaginertia="0.0030 0.0030 0.0029"/>
                  <geom type="sphere" size="0.06"/>
                  <body name="link7" pos="0 0 0">
                    <joint name="a7" axis="0 0 1" range="-2.9670597 2.9670597"/>
                    <inertial pos="0 0 0.06" mass="0.3" diaginertia="0.00026 0.00026 0.00024"/>
                    <geom type="cylinder" size="0.04 0.008" pos="0 0 0.07" rgba="0.3 0.3 0.3 1"/>
                    <body name="ee_frame" pos="0 0 0.078">
                      <site name="ee" size="0.012" rgba="0.1 0.8 0.1 1"/>
                    </body>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <!-- torque limits [N m]: 176, 176, 100, 100, 100, 38, 38 -->
    <motor name="a1" joint="a1" ctrlrange="-176 176"/>
    <motor name="a2" joint="a2" ctrlrange="-176 176"/>
    <motor name="a3" joint="a3" ctrlrange="-100 100"/>
    <motor name="a4" joint="a4" ctrlrange="-100 100"/>
    <motor name="a5" joint="a5" ctrlrange="-100 100"/>
    <motor name="a6" joint="a6" ctrlrange="-38 38"/>
    <motor name="a7" joint="a7" ctrlrange="-38 38"/>
  </actuator>
</mujoco>
