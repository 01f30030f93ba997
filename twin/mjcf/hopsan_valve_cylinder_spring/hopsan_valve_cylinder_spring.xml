<mujoco model="hopsan_valve_cylinder_spring">
  <!--
    Load of the Hopsan peer case "valve + cylinder + mass + stiff spring" (peer reference, see
    ../shared/peers/hopsan-valve-cylinder-spring/README.md and valve_cylinder_spring.hmf,
    called [VCS] here; Hopsan default component library, Apache-2.0; data only, no Hopsan code):
    a 10 kg mass on a horizontal slide, viscous friction to ground, pushed by the rod of a
    symmetric cylinder against a stiff spring to ground (the load cell and fixture of an
    air-load rig). The part only: no floor, no lights.

    Part frame: +x is extension (chamber A grows, the mass pushes into the spring). qpos of
    "mass_slide" is [VCS]'s piston_position: the displacement from mid stroke, 0 at the start.

    Force path: the hydraulic model (twin.experiments.hopsan.vcs_runner) computes the rod force
    pA*A1 - pB*A2 in N and writes it to the ctrl of actuator "rod_force", applied on
    "mass_slide". Cylinder_C carries no piston mass; the 10 kg of Mass#m is all that moves.
  -->
  <include file="../common/defaults.xml"/>

  <worldbody>
    <body name="cylinder_barrel" childclass="rig">
      <!-- Barrel: fixed to the world (no joint), visual only (massless geoms of class rig). -->
      <geom name="barrel_tube" class="oil_cylinder" type="cylinder" size="0.03 0.05"
            pos="0 0 0" zaxis="1 0 0"/>

      <body name="mass" pos="0 0 0">
        <!--
          [VCS] Translational_Spring: k = 1e7 N/m between the mass and
          Fixed_Position_Attachment, relaxed at the start position: stiffness 1e7, springref 0.
          [VCS] Mass#B = 2000 N s/m, viscous to ground: joint damping (integrated implicitly by
          implicitfast). Cylinder_C#B_p = 0. The stroke's end stops (+-0.05 m, Cylinder_C
          use_sl) are joint limits of class end_stop; the mass moves 3.5 mm at most, so they
          never act.
        -->
        <joint name="mass_slide" class="end_stop" type="slide" axis="1 0 0" range="-0.05 0.05"
               stiffness="1e7" springref="0" damping="2000"/>
        <!-- [VCS] Mass#m = 10 kg; rotational inertia irrelevant (one slide dof). -->
        <inertial pos="0 0 0" mass="10" diaginertia="0.1 0.1 0.1"/>
        <geom name="mass_piston" class="steel" type="cylinder" size="0.028 0.01"
              pos="0 0 0" zaxis="1 0 0"/>
        <geom name="mass_block" class="steel" type="box" size="0.04 0.04 0.04"
              pos="0.12 0 0"/>
        <geom name="mass_rod" class="steel" type="cylinder" size="0.01 0.05"
              pos="0.06 0 0" zaxis="1 0 0"/>
        <site name="mass_centre" class="pin" pos="0.12 0 0"/>
      </body>
    </body>
  </worldbody>

  <actuator>
    <!-- Rod force in N (computed outside MuJoCo), positive pushes towards +x; no limits. -->
    <general name="rod_force" joint="mass_slide" gainprm="1" biastype="none"
             ctrllimited="false" forcelimited="false"/>
  </actuator>

  <sensor>
    <jointpos name="mass_slide_pos" joint="mass_slide"/>
    <jointvel name="mass_slide_vel" joint="mass_slide"/>
  </sensor>
</mujoco>
