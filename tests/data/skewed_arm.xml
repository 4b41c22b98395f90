<!-- A four-body MJCF written to exercise from_mjcf: rotated bodies, joint anchors away from the
     body origins, skewed axes, a body with two joints (hinge then slide), a joint with a ref,
     an inertia from geoms, a body fixed to the chain, a locked finger branch, a tool site, and
     a free-floating cube beside the arm (not part of it). -->
<mujoco model="skewed_mjcf">
  <compiler angle="radian" autolimits="true"/>
  <option gravity="0.3 -0.2 -9.7"/>
  <worldbody>
    <body name="cube" pos="1 1 0.2">
      <freejoint/>
      <geom type="box" size="0.05 0.05 0.05" mass="0.3"/>
    </body>
    <body name="base" pos="0.1 0.2 0.3" euler="0.2 -0.1 0.4">
      <geom type="cylinder" size="0.1 0.05" mass="4"/>
      <body name="l1" pos="0.0 0.05 0.1" euler="0.3 0.2 -0.5">
        <joint name="j1" type="hinge" pos="0.01 0.0 -0.02" axis="0.2 0.1 1" range="-2 2"/>
        <inertial pos="0.02 0.01 0.1" quat="0.9 0.1 -0.2 0.3" mass="2.0" diaginertia="0.02 0.018 0.01"/>
        <body name="l2" pos="0.1 0.0 0.25" euler="-0.4 0.6 0.1">
          <joint name="j2" type="hinge" pos="0.0 0.02 0.0" axis="1 -0.5 0.2" ref="0.3"/>
          <joint name="j3" type="slide" pos="0.05 0.0 0.01" axis="0.1 1 0.3" range="-0.2 0.2"/>
          <inertial pos="0.12 0.01 -0.02" mass="1.5" fullinertia="0.004 0.02 0.019 0.0004 -0.0002 0.0001"/>
          <body name="l3" pos="0.25 0.0 0.0" euler="0.5 0.0 0.7">
            <joint name="j4" type="hinge" pos="0 0 0" axis="0 0.3 1" range="-2.5 2.5"/>
            <geom type="capsule" fromto="0 0 0 0.15 0.02 0.01" size="0.03" density="1000"/>
            <geom type="box" pos="0.1 0 0.05" euler="0.3 0.2 0.1" size="0.02 0.03 0.04" density="800"/>
            <body name="camera" pos="0.05 0.04 0.03" euler="1 0 0">
              <geom type="box" size="0.02 0.02 0.01" mass="0.1"/>
            </body>
            <body name="finger" pos="0.16 0.0 0.0" euler="0 0.4 0">
              <joint name="finger_joint" type="slide" axis="0 1 0" range="0 0.04"/>
              <inertial pos="0 0.01 0.02" mass="0.05" diaginertia="1e-5 1e-5 5e-6"/>
            </body>
            <site name="tool" pos="0.18 0.01 0.02" euler="0.3 -0.2 0.9"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>
