<!-- The cyclist on the training incline: a 3 degree downhill along +x, made by tilting
     gravity (9.81 m/s^2 at 3 degrees from the floor's normal), so the floor stays a plane and
     terrain variants are added with MjSpec like the spider's. -->
<mujoco model="cyclist scene">
  <include file="cyclist.xml"/>

  <option timestep="0.002" integrator="implicitfast" gravity="0.5134 0 -9.7966"/>

  <statistic center="2 0 0.7" extent="3"/>

  <visual>
    <headlight diffuse="0.6 0.6 0.6" ambient="0.3 0.3 0.3" specular="0 0 0"/>
    <global azimuth="120" elevation="-20" offwidth="1280" offheight="720"/>
  </visual>

  <asset>
    <texture type="skybox" builtin="gradient" rgb1="0.3 0.5 0.7" rgb2="0 0 0" width="512" height="3072"/>
    <texture type="2d" name="groundplane" builtin="checker" mark="edge" rgb1="0.3 0.35 0.25"
      rgb2="0.25 0.3 0.2" markrgb="0.8 0.8 0.8" width="300" height="300"/>
    <material name="groundplane" texture="groundplane" texuniform="true" texrepeat="2 2" reflectance="0.1"/>
  </asset>

  <worldbody>
    <light pos="0 0 5" dir="0 0 -1" directional="true"/>
    <geom name="floor" size="0 0 0.05" type="plane" material="groundplane" friction="1.0 0.005 0.0001"/>
  </worldbody>
</mujoco>
