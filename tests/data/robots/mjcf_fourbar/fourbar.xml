<mujoco model="fourbar">
  <!-- planar four-bar in the x-z plane, written (as MuJoCo requires of equality
       constraints) in a closed reference configuration: the crank at 1.05 rad -->
  <compiler angle="degree"/>
  <option gravity="0 0 9.81" timestep="0.001"/>
  <default>
    <geom type="capsule" size="0.01" rgba="0.7 0.7 0.7 1"/>
  </default>
  <worldbody>
    <light pos="0 -1 1" dir="0 1 -1"/>
    <geom name="floor" type="plane" size="1 1 0.1" pos="0 0 -0.5"/>
    <body name="crank" pos="0 0 0" euler="0 60.160568488736445 0">
      <joint name="crank_joint" type="hinge" axis="0 1 0" damping="0.01"/>
      <inertial pos="0.05 0 0" mass="1.2" diaginertia="1e-05 0.0010000000000000002 0.0010100000000000003"/>
      <geom fromto="0 0 0 0.1 0 0"/>
      <body name="coupler" pos="0.1 0 0" euler="0 -33.865472737044975 0">
        <joint name="coupler_joint" type="hinge" axis="0 1 0"/>
        <inertial pos="0.175 0 0" mass="2.5" diaginertia="2.0833333333333333e-05 0.02552083333333333 0.025541666666666664"/>
        <geom fromto="0 0 0 0.35 0 0"/>
        <site name="coupler_tip" pos="0.35 0 0"/>
      </body>
    </body>
    <body name="rocker" pos="0.3 0 0" euler="0 75.27603428049856 0">
      <joint name="rocker_joint" type="hinge" axis="0 1 0"/>
      <inertial pos="0.125 0 0" mass="1.8" diaginertia="1.5e-05 0.009375 0.009389999999999999"/>
      <geom fromto="0 0 0 0.25 0 0"/>
    </body>
  </worldbody>
  <equality>
    <connect name="pin" body1="coupler" body2="rocker" anchor="0.35 0 0" solref="0.002 1"/>
  </equality>
  <actuator>
    <motor name="crank_motor" joint="crank_joint" gear="1" ctrlrange="-10 10"/>
  </actuator>
</mujoco>
