<!-- 6-DoF electric underwater manipulator with a wrist F/T sensor and an ultrasonic probe,
     in front of a 40 cm pipe.  Written for this project (see fmus/plant/README.md).

     Frames (the contract the controllers rely on):
       world = base frame {B}: arm base at the origin, z up, gravity -z (9.81 m/s2).
       site ft_site  = sensor frame {S} (tool-side face of the F/T sensor, z along the tool axis).
       site tool_tip = tool frame {T} at the probe tip, same orientation as {S} (R_T^S = I),
                       z_T along the probe axis, out of the tip.
     Zero pose: the arm points straight up (+z_B); j2, j3, j5 pitch about the local y axis,
     j1, j4, j6 roll about the local z axis; j4, j5, j6 intersect at the wrist centre (link5 origin).

     Hydrodynamics are NOT MuJoCo's (opt.density = 0): the plant reads the numerics hydro:BODY,
     layout (all in the body frame):
       [0]     V        displaced volume (m3)
       [1:4]   r_b      centre of buoyancy (m)
       [4:7]   Cd       quadratic drag coefficient per body axis (1)
       [7:10]  A        projected area normal to each body axis (m2)
       [10:13] b_lin    linear skin-friction coefficient per axis (N.s/m)
       [13:16] c_ang    quadratic angular drag per axis (N.m.s2/rad2)
       [16:19] m_a      added mass per axis (kg)
       [19:22] I_a      added inertia per axis (kg.m2)
     Pipe materials: numerics pipe_material:K (K = 1..5), layout
       [wall thickness (m), Young's modulus (Pa), Poisson ratio, contact stiffness k (N/m),
        contact damping c (N.s/m), sliding friction mu, sound velocity at 20 C (m/s)]
     and pipe_physics:K, ultrasonic_probe, shedding:probe for the realistic preset and the echo
     (layouts next to them below).
-->
<mujoco model="underwater_manipulator">
  <compiler angle="radian" inertiafromgeom="false" autolimits="true"/>
  <option timestep="0.0005" gravity="0 0 -9.81" density="0" viscosity="0" integrator="Euler"
          cone="elliptic" impratio="1"/>
  <size memory="2M"/>

  <default>
    <!-- stiff, nearly hard dry friction (solreffriction/solimpfriction) so that a load below the
         friction torque does not creep; 2 ms = two steps of the largest physics_dt used, below
         which MuJoCo's refsafe would raise it and so make the friction depend on the step -->
    <joint type="hinge" limited="true" damping="2.0" frictionloss="1.5" armature="0.30"
           solreffriction="0.002 1" solimpfriction="0.99 0.999 0.001 0.5 2"/>
    <!-- arm geoms collide with the pipe (conaffinity 1) but not with each other; the proximal
         geoms (link1..link3) are visual only (contype 0), to save collision time (README) -->
    <geom contype="1" conaffinity="0" condim="3" friction="0.3 0.005 0.0001" rgba="0.85 0.6 0.1 1"/>
    <motor ctrllimited="true"/>
    <default class="wrist">
      <joint damping="0.5" frictionloss="0.4" armature="0.05"/>
    </default>
  </default>

  <worldbody>
    <geom name="base" type="cylinder" fromto="0 0 -0.10 0 0 0" size="0.075" contype="0" conaffinity="0" rgba="0.3 0.3 0.3 1"/>

    <body name="link1" pos="0 0 0">
      <joint name="j1" axis="0 0 1" range="-2.967 2.967"/>
      <inertial pos="0 0 0.12" mass="2.3" diaginertia="0.0135 0.0135 0.0045"/>
      <geom name="link1_col" contype="0" type="cylinder" fromto="0 0 0 0 0 0.16" size="0.06"/>
      <geom name="shoulder_housing" contype="0" type="cylinder" fromto="0 -0.08 0.2 0 0.08 0.2" size="0.06"/>

      <body name="link2" pos="0 0 0.2">
        <joint name="j2" axis="0 1 0" range="-2.0944 2.0944"/>
        <inertial pos="0 0 0.2" mass="3.0" diaginertia="0.0480 0.0480 0.0035"/>
        <geom name="upper_arm" contype="0" type="capsule" fromto="0 0 0.06 0 0 0.36" size="0.045"/>
        <geom name="elbow_housing" contype="0" type="cylinder" fromto="0 -0.06 0.42 0 0.06 0.42" size="0.05"/>

        <body name="link3" pos="0 0 0.42">
          <joint name="j3" axis="0 1 0" range="-2.618 2.618"/>
          <inertial pos="0 0 0.09" mass="1.9" diaginertia="0.0090 0.0090 0.0015"/>
          <geom name="forearm_a" contype="0" type="capsule" fromto="0 0 0.05 0 0 0.2" size="0.04"/>

          <body name="link4" pos="0 0 0.2">
            <joint name="j4" class="wrist" axis="0 0 1" range="-2.967 2.967"/>
            <inertial pos="0 0 0.10" mass="1.3" diaginertia="0.0042 0.0042 0.0008"/>
            <geom name="forearm_b" type="capsule" fromto="0 0 0.02 0 0 0.14" size="0.035"/>

            <body name="link5" pos="0 0 0.18">
              <joint name="j5" class="wrist" axis="0 1 0" range="-2.0944 2.0944"/>
              <inertial pos="0 0 0.02" mass="0.9" diaginertia="0.0012 0.0010 0.0008"/>
              <geom name="wrist_housing" type="cylinder" fromto="0 -0.045 0 0 0.045 0" size="0.035"/>

              <body name="link6" pos="0 0 0.06">
                <joint name="j6" class="wrist" axis="0 0 1" range="-3.054 3.054"/>
                <!-- includes the flange and the whole F/T sensor housing (0.3 kg) -->
                <inertial pos="0 0 0.012" mass="0.8" diaginertia="0.0006 0.0006 0.0005"/>
                <geom name="flange" type="cylinder" fromto="0 0 -0.02 0 0 0.02" size="0.035"/>

                <!-- welded F/T sensor (Sunrise M3714BP-like, 75 mm x 40 mm).  Massless here: its mass and
                     volume are lumped into link6, so the tool side of the measurement is the probe. -->
                <body name="ft_sensor" pos="0 0 0.02">
                  <geom name="ft_housing" type="cylinder" fromto="0 0 0 0 0 0.04" size="0.0375" rgba="0.2 0.2 0.2 1"/>
                  <site name="ft_site" pos="0 0 0.04" size="0.01" rgba="1 0 0 1"/>

                  <!-- ultrasonic thickness probe with its holder: the tool of eq. (5) -->
                  <body name="probe" pos="0 0 0.04">
                    <inertial pos="0.006 -0.002 0.045" mass="0.75" diaginertia="0.00105 0.00105 0.00075"/>
                    <geom name="probe_holder" type="cylinder" fromto="0 0 0 0 0 0.03" size="0.05" rgba="0.1 0.3 0.8 1"/>
                    <geom name="probe_body" type="cylinder" fromto="0 0 0.03 0 0 0.145" size="0.015" rgba="0.1 0.3 0.8 1"/>
                    <!-- collides with the pipe only through the explicit <pair> below (material-dependent) -->
                    <geom name="probe_tip" type="sphere" pos="0 0 0.145" size="0.015" contype="0" conaffinity="0" rgba="0.9 0.9 0.9 1"/>
                    <site name="tool_tip" pos="0 0 0.16" size="0.005" rgba="0 1 0 1"/>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>

    <!-- inspection target: 40 cm pipe, axis = local z of body "pipe".  Its pose and material are
         overwritten by the FMU parameters pipe_pos_B[1..3], pipe_rpy_B[1..3], pipe_material. -->
    <body name="pipe" pos="0.6 0 -0.3" quat="0.70710678 -0.70710678 0 0">
      <geom name="pipe" type="cylinder" size="0.2 1.0" contype="0" conaffinity="1" condim="3"
            friction="0.25 0.005 0.0001" solimp="0.9 0.9 0.001 0.5 2" rgba="0.6 0.6 0.65 1"/>
    </body>
  </worldbody>

  <contact>
    <!-- probe tip on the pipe: solref/solimp/friction set by the FMU from pipe_material (README);
         the realistic preset's spring-damper contact also sets the impedance and impratio -->
    <pair name="probe_pipe" geom1="probe_tip" geom2="pipe" condim="3" friction="0.25 0.25 0.005 0.0001 0.0001"
          solref="-2273 -10" solimp="0.9 0.9 0.001 0.5 2"/>
  </contact>

  <actuator>
    <!-- joint torque motors; ctrlrange = motor torque limit at the joint (N.m) -->
    <motor name="m1" joint="j1" gear="1" ctrlrange="-100 100"/>
    <motor name="m2" joint="j2" gear="1" ctrlrange="-150 150"/>
    <motor name="m3" joint="j3" gear="1" ctrlrange="-80 80"/>
    <motor name="m4" joint="j4" gear="1" ctrlrange="-30 30"/>
    <motor name="m5" joint="j5" gear="1" ctrlrange="-30 30"/>
    <motor name="m6" joint="j6" gear="1" ctrlrange="-15 15"/>
  </actuator>

  <sensor>
    <!-- MuJoCo's force/torque on a site: the interaction between ft_sensor's subtree and link6,
         in the site frame; the plant converts it to the sign contract of ft_raw_S -->
    <force name="ft_force" site="ft_site"/>
    <torque name="ft_torque" site="ft_site"/>
  </sensor>

  <custom>
    <numeric name="q0" data="0 0.7678 1.4274 0 0.9463 0"/>
    <!--                          V        r_b                 Cd            A                       b_lin              c_ang                  m_a              I_a -->
    <numeric name="hydro:link1" data="1.30e-3  0 0 0.12       1.0 1.0 0.9   0.026 0.026 0.0113      0.05 0.05 0.05     0.010 0.010 0.0005     1.6 1.6 0.3      0.004 0.004 0.0001"/>
    <numeric name="hydro:link2" data="1.60e-3  0 0 0.21       1.1 1.1 0.9   0.040 0.040 0.0064      0.12 0.12 0.12     0.048 0.048 0.0002     2.7 2.7 0.2      0.040 0.040 0.0001"/>
    <numeric name="hydro:link3" data="1.00e-3  0 0 0.10       1.1 1.1 0.9   0.0176 0.0176 0.0050    0.05 0.05 0.05     0.004 0.004 0.0001     1.0 1.0 0.1      0.003 0.003 0.0001"/>
    <numeric name="hydro:link4" data="0.70e-3  0 0 0.09       1.1 1.1 0.9   0.0126 0.0126 0.0038    0.04 0.04 0.04     0.002 0.002 0.0001     0.7 0.7 0.07     0.002 0.002 0.0001"/>
    <numeric name="hydro:link5" data="0.45e-3  0 0 0.01       1.0 0.9 1.0   0.0063 0.0038 0.0063    0.02 0.02 0.02     0.0002 0.0002 0.0002   0.35 0.15 0.35   0.0002 0.0001 0.0002"/>
    <numeric name="hydro:link6" data="0.35e-3  0 0 0.01       1.0 1.0 0.9   0.0042 0.0042 0.0038    0.02 0.02 0.02     0.0001 0.0001 0.0001   0.2 0.2 0.1      0.0001 0.0001 0.0001"/>
    <numeric name="hydro:probe" data="3.24e-4  -0.004 0.002 0.036  1.0 1.0 1.1   0.0060 0.0060 0.00785   0.02 0.02 0.02     0.0003 0.0003 0.0001   0.25 0.25 0.15   0.0002 0.0002 0.0002"/>
    <!-- thickness  E       nu     k (N/m)    c (N.s/m)  mu    sound velocity -->
    <numeric name="pipe_material:1" data="0.0018 193e9 0.29 1.564e4 62.0 0.25 5740"/>
    <numeric name="pipe_material:2" data="0.0028 193e9 0.29 5.781e4 119.2 0.25 5740"/>
    <numeric name="pipe_material:3" data="0.0038 193e9 0.29 1.395e5 185.1 0.25 5740"/>
    <numeric name="pipe_material:4" data="0.0060 3.0e9 0.38 9.005e3 94.05 0.35 2380"/>
    <numeric name="pipe_material:5" data="0.0090 3.0e9 0.38 2.995e4 171.5 0.35 2380"/>
    <!-- more of each pipe material (fmus/plant/README.md, "Ultrasonic echo", "Contact"):
         [temperature slope of the sound velocity of pipe_material:K (m/s/K; that velocity is at
          20 C), density (kg/m3), material loss factor] -->
    <numeric name="pipe_physics:1" data="-1.04 7900 0.001"/>
    <numeric name="pipe_physics:2" data="-1.04 7900 0.001"/>
    <numeric name="pipe_physics:3" data="-1.04 7900 0.001"/>
    <numeric name="pipe_physics:4" data="-3.0 1400 0.02"/>
    <numeric name="pipe_physics:5" data="-3.0 1400 0.02"/>
    <!-- the thickness probe's transducer: [centre frequency (Hz), element diameter (m),
         acoustic impedance of its wear face (kg/(m2 s)), fractional -6 dB bandwidth,
         force that seats its face (N)] -->
    <numeric name="ultrasonic_probe" data="5e6 0.010 3.2e6 0.5 2.0"/>
    <!-- vortex shedding from the probe cylinder (geom probe_body): [Strouhal number,
         RMS lift coefficient, relative half-width of the shedding line] -->
    <numeric name="shedding:probe" data="0.2 0.45 0.1"/>
    <text name="pipe_material_names" data="1 stainless steel 1.8 mm; 2 stainless steel 2.8 mm; 3 stainless steel 3.8 mm; 4 PVC 6 mm; 5 PVC 9 mm"/>
  </custom>
</mujoco>
