<mujoco model="hopsan_position_servo">
  <!--
    Load of Hopsan's example model "Position Servo" (peer reference, see
    ../shared/peers/hopsan-position-servo/README.md and position_servo.hmf, called [HMF] here;
    Hopsan default component library, Apache-2.0; data only, no Hopsan code): a 100 kg mass on a
    horizontal slide with a 100 N/m spring to ground, driven by the piston of a double-acting
    cylinder. The part only: no floor, no lights.

    Part frame: +x is the direction in which chamber A (Hopsan's port P1) grows, i.e. Hopsan's
    position sensor on the mass (Position_Sensor#out). qpos of "mass_slide" IS that position:
    0 = piston at the chamber-A end of the 1 m stroke, 1 = at the chamber-B end.

    Force path: the hydraulic model (twin.peers.hopsan_position_servo) computes the piston force
    pA*A1 - pB*A2 in N and writes it to the ctrl of actuator "piston_force", applied on
    "mass_slide". The piston and rod have no mass of their own in [HMF] (Cylinder_C carries no
    mass; the 100 kg is Mass#m), so the mass below is all that moves.
  -->
  <include file="../common/defaults.xml"/>

  <worldbody>
    <body name="cylinder_barrel" childclass="rig">
      <!--
        Barrel: fixed to the world (no joint), visual only (massless geoms of class rig):
        1 m stroke along +x from its chamber-A end at x = 0.
      -->
      <geom name="barrel_tube" class="oil_cylinder" type="cylinder" size="0.03 0.5"
            pos="0.5 0 0" zaxis="1 0 0"/>

      <body name="mass" pos="0 0 0">
        <!--
          [HMF] Mass: m = 100 kg, B = 0, k = 0, x_min = 0 m, x_max = 1 m. The stops are
          Hopsan's (the mass clamps its position to [x_min, x_max] and zeroes its velocity)
          and Cylinder_C's end stops (use_sl, same interval); here they are MuJoCo joint limits
          of class end_stop (common/defaults.xml), soft and well damped. In the reference run
          the mass leaves x = 0 in the first millisecond and stays within 0.15..0.82 m after,
          so neither stop model acts on the compared trajectory except at t = 0.

          [HMF] Translational_Spring: k = 100 N/m between the mass and Fixed_Position_Attachment,
          both at position 0 at the start (all start positions 0), so the spring is relaxed at
          x = 0: stiffness 100, springref 0. It is a small force here (20 N at 0.2 m against
          pressure forces of tens of kN).

          Viscous friction: [HMF] Mass#B = 0 and Cylinder_C#B_p = 0, so no damping.
        -->
        <joint name="mass_slide" class="end_stop" type="slide" axis="1 0 0" range="0 1"
               stiffness="100" springref="0"/>
        <!-- [HMF] Mass#m = 100 kg; rotational inertia irrelevant (one slide dof). -->
        <inertial pos="0 0 0" mass="100" diaginertia="1 1 1"/>
        <geom name="mass_piston" class="steel" type="cylinder" size="0.028 0.01"
              pos="0 0 0" zaxis="1 0 0"/>
        <geom name="mass_block" class="steel" type="box" size="0.05 0.05 0.05"
              pos="1.1 0 0"/>
        <geom name="mass_rod" class="steel" type="cylinder" size="0.01 0.55"
              pos="0.55 0 0" zaxis="1 0 0"/>
        <site name="mass_centre" class="pin" pos="1.1 0 0"/>
      </body>
    </body>
  </worldbody>

  <actuator>
    <!-- Piston force in N (computed outside MuJoCo), positive pushes towards +x; no limits. -->
    <general name="piston_force" joint="mass_slide" gainprm="1" biastype="none"
             ctrllimited="false" forcelimited="false"/>
  </actuator>

  <sensor>
    <jointpos name="mass_slide_pos" joint="mass_slide"/>
    <jointvel name="mass_slide_vel" joint="mass_slide"/>
  </sensor>
</mujoco>
