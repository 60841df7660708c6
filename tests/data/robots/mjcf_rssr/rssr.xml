<mujoco model="rssr">
  <!-- spatial RSSR linkage: a crank (hinge about z) and a rocker (hinge about x) joined
       by a coupler rod with a ball joint at each end (the second one a connect
       constraint). The coupler spins freely about its own axis: mobility 2, one motor,
       one idle DOF. Written in a closed reference configuration, as MuJoCo requires of
       equality constraints: crank tip (0.1, 0, 0), rocker tip (0.3, 0.2, 0.15) m. -->
  <compiler angle="radian"/>
  <option gravity="0 0 -9.81" timestep="0.002"/>
  <default>
    <geom type="capsule" size="0.008" rgba="0.6 0.6 0.7 1"/>
  </default>
  <worldbody>
    <light pos="0 -1 1" dir="0 1 -1"/>
    <geom name="floor" type="plane" size="1 1 0.1" pos="0 0 -0.3"/>
    <body name="crank" pos="0 0 0">
      <joint name="crank_joint" type="hinge" axis="0 0 1" damping="0.002"/>
      <inertial pos="0.05 0 0" mass="0.3" diaginertia="1e-05 0.00025 0.00025"/>
      <geom fromto="0 0 0 0.1 0 0"/>
      <body name="coupler" pos="0.1 0 0" zaxis="0.2 0.2 0.15">
        <joint name="coupler_ball" type="ball"/>
        <inertial pos="0 0 0.16007810593582122" mass="0.15" diaginertia="0.00128125 0.00128125 1e-05"/>
        <geom fromto="0 0 0 0 0 0.32015621187164245"/>
      </body>
    </body>
    <body name="rocker" pos="0.3 0.2 0">
      <joint name="rocker_joint" type="hinge" axis="1 0 0"/>
      <inertial pos="0 0 0.075" mass="0.25" diaginertia="0.00046875 0.00046875 1.5e-05"/>
      <geom fromto="0 0 0 0 0 0.15"/>
    </body>
  </worldbody>
  <equality>
    <connect name="ball2" body1="coupler" body2="rocker" anchor="0 0 0.32015621187164245" solref="0.004 1"/>
  </equality>
  <actuator>
    <motor name="crank_motor" joint="crank_joint" gear="1" ctrlrange="-2 2"/>
  </actuator>
</mujoco>
