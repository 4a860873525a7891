<!-- The snowboarder on the training slope: 8 degrees downhill along +x, made by tilting
     gravity, so the floor stays a plane that the board's contact pairs name, and bumps are
     added with MjSpec like the spider's terrains. Air drag (density 1.2 kg/m^3) caps the speed. -->
<mujoco model="snowboarder scene">
  <include file="snowboarder.xml"/>

  <option timestep="0.002" integrator="implicitfast" gravity="1.3653 0 -9.7145" density="1.2"/>

  <statistic center="2 0 0.8" extent="3"/>

  <visual>
    <headlight diffuse="0.6 0.6 0.6" ambient="0.3 0.3 0.3" specular="0 0 0"/>
    <global azimuth="120" elevation="-20" offwidth="1280" offheight="720"/>
  </visual>

  <asset>
    <texture type="skybox" builtin="gradient" rgb1="0.4 0.6 0.8" rgb2="0 0 0" width="512" height="3072"/>
    <texture type="2d" name="snow" builtin="checker" mark="edge" rgb1="0.92 0.94 0.97"
      rgb2="0.85 0.88 0.93" markrgb="0.6 0.65 0.75" width="300" height="300"/>
    <material name="snow" texture="snow" texuniform="true" texrepeat="2 2" reflectance="0.05"/>
  </asset>

  <worldbody>
    <light pos="0 0 5" dir="0 0 -1" directional="true"/>
    <geom name="floor" size="0 0 0.05" type="plane" material="snow" friction="0.6 0.005 0.0001"/>
  </worldbody>

  <sensor>
    <!-- each servo's torque [N m], as a real servo reports its load (a Dynamixel's Present
         Current; sim2real's deploy loop does not read it yet): inputs a policy may read in
         simulation (`sim2real ppo snowboarder --observe L_knee_force:400`). Sensors do not
         change the physics; they live here, not in snowboarder.xml, so the policies made
         for that file (its model_sha256) still load -->
    <actuatorfrc name="hip_bend_force" actuator="hip_bend_act"/>
    <actuatorfrc name="hip_twist_force" actuator="hip_twist_act"/>
    <actuatorfrc name="L_knee_force" actuator="L_knee_act"/>
    <actuatorfrc name="R_knee_force" actuator="R_knee_act"/>
    <actuatorfrc name="L_ankle_force" actuator="L_ankle_act"/>
    <actuatorfrc name="R_ankle_force" actuator="R_ankle_act"/>
  </sensor>
</mujoco>
