<!-- The URDF quadruped's world: floor, light, physics options. It includes nothing: the
     robot comes from quadruped.urdf, which sim2real.sim.urdf attaches at load time. -->
<mujoco model="quadruped scene">
  <option timestep="0.002" integrator="implicitfast"/>
  <worldbody>
    <light pos="0 0 1.5" dir="0 0 -1" directional="true"/>
    <geom name="floor" size="0 0 0.05" type="plane" friction="1.0 0.005 0.0001"/>
  </worldbody>
</mujoco>
