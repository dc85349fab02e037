<!--
  KUKA LBR iiwa 14 R820: kinematics-only MuJoCo model for mpadapt (capsules, no meshes).

  Where the numbers come from
  - Standard DH table of the LBR iiwa 14 R820 (as in mpadapt/kinematics.py):
      a = 0;  d = 0.36, 0, 0.42, 0, 0.40, 0, 0.126 m;
      alpha = -90, 90, 90, -90, -90, 90, 0 deg.
    The lengths are KUKA's data-sheet dimensions: base to axis A2 0.36 m, A2 to A4 0.42 m,
    A4 to A6 0.40 m, A6 to the flange 0.126 m.
  - Joint limits from KUKA's data sheet: A1, A3, A5 +-170 deg; A2, A4, A6 +-120 deg; A7 +-175 deg.

  Conversion to MuJoCo bodies (the modified-DH equivalent of the standard table): the frame of
  body "link{i}" is DH frame i-1 turned by Rz(q_i), so its hinge is the local z axis through the
  origin. Relative to its parent, body link{i} then sits at pos = (0, 0, d_{i-1}) with
  quat = Rx(alpha_{i-1}) = (cos(alpha_{i-1}/2), sin(alpha_{i-1}/2), 0, 0); link1 sits at the base
  origin. The site "flange" is DH frame 7: pos = (0, 0, d_7) in link7 (alpha_7 = 0).
  0.7071067811865476 = cos(45 deg) = sin(45 deg).

  Geometry (capsule radii, rough iiwa link diameters) is for display and contact only; it does
  not enter the kinematics check.
-->
<mujoco model="iiwa14">
  <compiler angle="degree" autolimits="true"/>
  <option gravity="0 0 -9.81"/>

  <default>
    <joint type="hinge" axis="0 0 1" damping="0.5"/>
    <geom type="capsule" rgba="0.92 0.45 0.02 1" contype="1" conaffinity="1"/>
  </default>

  <worldbody>
    <light pos="0 -1.5 2.5" dir="0 0.5 -1"/>
    <geom name="floor" type="plane" size="2 2 0.05" rgba="0.85 0.85 0.85 1" contype="0" conaffinity="0"/>
    <body name="base" pos="0 0 0">
      <geom name="base_geom" type="cylinder" size="0.09 0.05" pos="0 0 0.05" rgba="0.3 0.3 0.3 1"/>

      <!-- A1: DH frame 0 -->
      <body name="link1" pos="0 0 0" quat="1 0 0 0">
        <joint name="joint1" range="-170 170"/>
        <geom name="link1_geom" fromto="0 0 0.10 0 0 0.36" size="0.07"/>

        <!-- A2: d1 = 0.36, alpha1 = -90 deg -->
        <body name="link2" pos="0 0 0.36" quat="0.7071067811865476 -0.7071067811865476 0 0">
          <joint name="joint2" range="-120 120"/>
          <geom name="link2_geom" fromto="0 0 -0.06 0 0 0.06" size="0.07"/>

          <!-- A3: d2 = 0, alpha2 = +90 deg -->
          <body name="link3" pos="0 0 0" quat="0.7071067811865476 0.7071067811865476 0 0">
            <joint name="joint3" range="-170 170"/>
            <geom name="link3_geom" fromto="0 0 0.06 0 0 0.42" size="0.065"/>

            <!-- A4: d3 = 0.42, alpha3 = +90 deg -->
            <body name="link4" pos="0 0 0.42" quat="0.7071067811865476 0.7071067811865476 0 0">
              <joint name="joint4" range="-120 120"/>
              <geom name="link4_geom" fromto="0 0 -0.06 0 0 0.06" size="0.065"/>

              <!-- A5: d4 = 0, alpha4 = -90 deg -->
              <body name="link5" pos="0 0 0" quat="0.7071067811865476 -0.7071067811865476 0 0">
                <joint name="joint5" range="-170 170"/>
                <geom name="link5_geom" fromto="0 0 0.06 0 0 0.40" size="0.06"/>

                <!-- A6: d5 = 0.40, alpha5 = -90 deg -->
                <body name="link6" pos="0 0 0.40" quat="0.7071067811865476 -0.7071067811865476 0 0">
                  <joint name="joint6" range="-120 120"/>
                  <geom name="link6_geom" fromto="0 0 -0.05 0 0 0.05" size="0.06"/>

                  <!-- A7: d6 = 0, alpha6 = +90 deg -->
                  <body name="link7" pos="0 0 0" quat="0.7071067811865476 0.7071067811865476 0 0">
                    <joint name="joint7" range="-175 175"/>
                    <geom name="link7_geom" fromto="0 0 0.03 0 0 0.11" size="0.045" rgba="0.3 0.3 0.3 1"/>
                    <!-- DH frame 7, the flange: d7 = 0.126, alpha7 = 0 -->
                    <site name="flange" pos="0 0 0.126" quat="1 0 0 0" size="0.01" rgba="0 0.6 0 1"/>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>
