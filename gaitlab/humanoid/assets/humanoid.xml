<!--
  gaitlab humanoid: a JAXON-scale biped (about 1.85 m, 117 kg) written for this project.

  Built from primitives only. Kinematics chosen so that an analytic leg IK applies:
  hip yaw (z) - hip roll (x) - hip pitch (y) axes intersect at the hip point, the knee is a
  pitch joint on the thigh axis, ankle pitch (y) - ankle roll (x) axes intersect at the ankle
  point.  Thigh 0.42 m, shank 0.42 m, ankle 0.10 m above the sole.  Sole rectangle relative to
  the ankle: x in [-0.095, 0.115] m, y in [-0.065, 0.065] m (JAXON's sole).

  Collisions: only the four sole-corner spheres of each foot collide (contype=1, conaffinity=0).
  Whatever they should stand on (floor, stepping stones) must have contype=0, conaffinity=1.
  Nothing else collides, so MJX pays for 8 sphere contacts per ground geom.

  Solver settings, chosen for MJX speed at a 2 ms step:
  - integrator implicitfast: actuator kv and joint damping are integrated implicitly, so stiff
    position servos stay stable at 2 ms without tiny timesteps;
  - Newton solver with iterations=4, ls_iterations=8: Newton converges in 1-3 iterations on
    these sphere contacts; the low caps bound the MJX while-loops (fixed cost per step);
  - pyramidal friction cone (MJX default, cheaper than elliptic), condim 3.
  Joint armature models the geared rotor inertia of a robot of this size and helps the servos.
-->
<mujoco model="gaitlab_humanoid">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.002" integrator="implicitfast" solver="Newton" iterations="4"
          ls_iterations="8" cone="pyramidal"/>
  <size memory="4M"/>

  <visual>
    <headlight diffuse="0.6 0.6 0.6" ambient="0.3 0.3 0.3" specular="0 0 0"/>
    <global offwidth="1280" offheight="720"/>
  </visual>

  <asset>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.2 0.3 0.4" rgb2="0.25 0.35 0.45"
             width="512" height="512" mark="edge" markrgb="0.6 0.6 0.6"/>
    <material name="grid" texture="grid" texrepeat="1 1" texuniform="true" reflectance="0.1"/>
    <material name="body" rgba="0.75 0.75 0.8 1"/>
    <material name="dark" rgba="0.25 0.25 0.3 1"/>
    <material name="sole" rgba="0.8 0.3 0.2 1"/>
  </asset>

  <default>
    <joint armature="1.0" damping="2.0" frictionloss="0"/>
    <geom contype="0" conaffinity="0" material="body" group="1"/>
    <site group="3" size="0.01"/>
    <position ctrllimited="true" forcelimited="true"/>
    <default class="sole_contact">
      <geom type="sphere" size="0.01" contype="1" conaffinity="0" condim="3" friction="1.0 0.005 0.0001"
            solref="0.005 1" solimp="0.95 0.99 0.001"
            material="sole" group="2" mass="0.05"/>
    </default>
    <default class="arm">
      <joint armature="0.2" damping="1.0"/>
    </default>
  </default>

  <worldbody>
    <light name="sun" pos="0 0 4" dir="0 0 -1" directional="true" diffuse="0.6 0.6 0.6"/>
    <body name="pelvis" pos="0 0 0.95">
      <freejoint name="root"/>
      <site name="pelvis_site" pos="0 0 0"/>
      <geom name="pelvis_geom" type="box" size="0.11 0.15 0.07" mass="15"/>
      <camera name="track" mode="trackcom" pos="0.3 -3.6 0.4" xyaxes="1 0 0 0 0.1 1"/>

      <body name="torso" pos="0 0 0.1">
        <joint name="waist_y" axis="0 0 1" range="-0.8 0.8"/>
        <joint name="waist_p" axis="0 1 0" range="-0.3 0.6"/>
        <site name="torso_site" pos="0 0 0.3"/>
        <geom name="chest_geom" type="box" pos="0 0 0.25" size="0.12 0.17 0.2" mass="40"/>
        <geom name="neck_geom" type="capsule" fromto="0 0 0.45 0 0 0.55" size="0.04" mass="1"/>
        <geom name="head_geom" type="sphere" pos="0 0 0.66" size="0.11" mass="6" material="dark"/>

        <body name="l_upper_arm" pos="0 0.23 0.4">
          <joint name="l_shoulder_p" class="arm" axis="0 1 0" range="-2.5 1.0"/>
          <joint name="l_shoulder_r" class="arm" axis="1 0 0" range="-0.2 1.6"/>
          <joint name="l_shoulder_y" class="arm" axis="0 0 1" range="-1.2 1.2"/>
          <geom name="l_upper_arm_geom" type="capsule" fromto="0 0.02 0 0 0.02 -0.28" size="0.045" mass="4.5"/>
          <body name="l_forearm" pos="0 0.02 -0.28">
            <joint name="l_elbow" class="arm" axis="0 1 0" range="-2.2 0"/>
            <geom name="l_forearm_geom" type="capsule" fromto="0 0 0 0 0 -0.26" size="0.04" mass="3.5"/>
          </body>
        </body>
        <body name="r_upper_arm" pos="0 -0.23 0.4">
          <joint name="r_shoulder_p" class="arm" axis="0 1 0" range="-2.5 1.0"/>
          <joint name="r_shoulder_r" class="arm" axis="1 0 0" range="-1.6 0.2"/>
          <joint name="r_shoulder_y" class="arm" axis="0 0 1" range="-1.2 1.2"/>
          <geom name="r_upper_arm_geom" type="capsule" fromto="0 -0.02 0 0 -0.02 -0.28" size="0.045" mass="4.5"/>
          <body name="r_forearm" pos="0 -0.02 -0.28">
            <joint name="r_elbow" class="arm" axis="0 1 0" range="-2.2 0"/>
            <geom name="r_forearm_geom" type="capsule" fromto="0 0 0 0 0 -0.26" size="0.04" mass="3.5"/>
          </body>
        </body>
      </body>

      <body name="l_hip_yaw_link" pos="0 0.09 -0.1">
        <joint name="l_hip_y" axis="0 0 1" range="-0.6 0.6"/>
        <geom name="l_hip_yaw_geom" type="sphere" size="0.05" mass="1.0" material="dark"/>
        <body name="l_hip_roll_link">
          <joint name="l_hip_r" axis="1 0 0" range="-0.5 0.7"/>
          <geom name="l_hip_roll_geom" type="sphere" size="0.04" mass="1.0" material="dark"/>
          <body name="l_thigh">
            <joint name="l_hip_p" axis="0 1 0" range="-2.0 0.7"/>
            <geom name="l_thigh_geom" type="capsule" fromto="0 0 -0.03 0 0 -0.39" size="0.065" mass="10"/>
            <body name="l_shank" pos="0 0 -0.42">
              <joint name="l_knee" axis="0 1 0" range="0 2.4"/>
              <geom name="l_shank_geom" type="capsule" fromto="0 0 -0.03 0 0 -0.39" size="0.055" mass="6"/>
              <body name="l_foot" pos="0 0 -0.42">
                <joint name="l_ankle_p" axis="0 1 0" range="-1.0 0.8"/>
                <joint name="l_ankle_r" axis="1 0 0" range="-0.5 0.5"/>
                <site name="l_ankle" pos="0 0 0"/>
                <site name="l_sole" pos="0 0 -0.1"/>
                <geom name="l_foot_geom" type="box" pos="0.01 0 -0.075" size="0.105 0.065 0.025" mass="2.8"/>
                <geom name="l_sole_fl" class="sole_contact" pos="0.115 0.065 -0.09"/>
                <geom name="l_sole_fr" class="sole_contact" pos="0.115 -0.065 -0.09"/>
                <geom name="l_sole_bl" class="sole_contact" pos="-0.095 0.065 -0.09"/>
                <geom name="l_sole_br" class="sole_contact" pos="-0.095 -0.065 -0.09"/>
              </body>
            </body>
          </body>
        </body>
      </body>

      <body name="r_hip_yaw_link" pos="0 -0.09 -0.1">
        <joint name="r_hip_y" axis="0 0 1" range="-0.6 0.6"/>
        <geom name="r_hip_yaw_geom" type="sphere" size="0.05" mass="1.0" material="dark"/>
        <body name="r_hip_roll_link">
          <joint name="r_hip_r" axis="1 0 0" range="-0.7 0.5"/>
          <geom name="r_hip_roll_geom" type="sphere" size="0.04" mass="1.0" material="dark"/>
          <body name="r_thigh">
            <joint name="r_hip_p" axis="0 1 0" range="-2.0 0.7"/>
            <geom name="r_thigh_geom" type="capsule" fromto="0 0 -0.03 0 0 -0.39" size="0.065" mass="10"/>
            <body name="r_shank" pos="0 0 -0.42">
              <joint name="r_knee" axis="0 1 0" range="0 2.4"/>
              <geom name="r_shank_geom" type="capsule" fromto="0 0 -0.03 0 0 -0.39" size="0.055" mass="6"/>
              <body name="r_foot" pos="0 0 -0.42">
                <joint name="r_ankle_p" axis="0 1 0" range="-1.0 0.8"/>
                <joint name="r_ankle_r" axis="1 0 0" range="-0.5 0.5"/>
                <site name="r_ankle" pos="0 0 0"/>
                <site name="r_sole" pos="0 0 -0.1"/>
                <geom name="r_foot_geom" type="box" pos="0.01 0 -0.075" size="0.105 0.065 0.025" mass="2.8"/>
                <geom name="r_sole_fl" class="sole_contact" pos="0.115 0.065 -0.09"/>
                <geom name="r_sole_fr" class="sole_contact" pos="0.115 -0.065 -0.09"/>
                <geom name="r_sole_bl" class="sole_contact" pos="-0.095 0.065 -0.09"/>
                <geom name="r_sole_br" class="sole_contact" pos="-0.095 -0.065 -0.09"/>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <!-- Position servos: ctrl is the joint angle target [rad]; kp [N m/rad], kv [N m s/rad],
       forcerange = torque limit [N m] of a JAXON-class drive. -->
  <actuator>
    <position name="l_hip_y"  joint="l_hip_y"  kp="4000" kv="80"  ctrlrange="-0.6 0.6" forcerange="-250 250"/>
    <position name="l_hip_r"  joint="l_hip_r"  kp="30000" kv="1500" ctrlrange="-0.5 0.7" forcerange="-400 400"/>
    <position name="l_hip_p"  joint="l_hip_p"  kp="30000" kv="1500" ctrlrange="-2.0 0.7" forcerange="-400 400"/>
    <position name="l_knee"   joint="l_knee"   kp="30000" kv="1500" ctrlrange="0 2.4" forcerange="-500 500"/>
    <position name="l_ankle_p" joint="l_ankle_p" kp="20000" kv="1200" ctrlrange="-1.0 0.8" forcerange="-350 350"/>
    <position name="l_ankle_r" joint="l_ankle_r" kp="20000" kv="1200" ctrlrange="-0.5 0.5" forcerange="-250 250"/>
    <position name="r_hip_y"  joint="r_hip_y"  kp="4000" kv="80"  ctrlrange="-0.6 0.6" forcerange="-250 250"/>
    <position name="r_hip_r"  joint="r_hip_r"  kp="30000" kv="1500" ctrlrange="-0.7 0.5" forcerange="-400 400"/>
    <position name="r_hip_p"  joint="r_hip_p"  kp="30000" kv="1500" ctrlrange="-2.0 0.7" forcerange="-400 400"/>
    <position name="r_knee"   joint="r_knee"   kp="30000" kv="1500" ctrlrange="0 2.4" forcerange="-500 500"/>
    <position name="r_ankle_p" joint="r_ankle_p" kp="20000" kv="1200" ctrlrange="-1.0 0.8" forcerange="-350 350"/>
    <position name="r_ankle_r" joint="r_ankle_r" kp="20000" kv="1200" ctrlrange="-0.5 0.5" forcerange="-250 250"/>
    <position name="waist_y"  joint="waist_y"  kp="4000" kv="100" ctrlrange="-0.8 0.8" forcerange="-300 300"/>
    <position name="waist_p"  joint="waist_p"  kp="8000" kv="200" ctrlrange="-0.3 0.6" forcerange="-400 400"/>
    <position name="l_shoulder_p" joint="l_shoulder_p" kp="1500" kv="40" ctrlrange="-2.5 1.0" forcerange="-200 200"/>
    <position name="l_shoulder_r" joint="l_shoulder_r" kp="1500" kv="40" ctrlrange="-0.2 1.6" forcerange="-200 200"/>
    <position name="l_shoulder_y" joint="l_shoulder_y" kp="600"  kv="15" ctrlrange="-1.2 1.2" forcerange="-100 100"/>
    <position name="l_elbow"      joint="l_elbow"      kp="800"  kv="20" ctrlrange="-2.2 0"   forcerange="-120 120"/>
    <position name="r_shoulder_p" joint="r_shoulder_p" kp="1500" kv="40" ctrlrange="-2.5 1.0" forcerange="-200 200"/>
    <position name="r_shoulder_r" joint="r_shoulder_r" kp="1500" kv="40" ctrlrange="-1.6 0.2" forcerange="-200 200"/>
    <position name="r_shoulder_y" joint="r_shoulder_y" kp="600"  kv="15" ctrlrange="-1.2 1.2" forcerange="-100 100"/>
    <position name="r_elbow"      joint="r_elbow"      kp="800"  kv="20" ctrlrange="-2.2 0"   forcerange="-120 120"/>
  </actuator>

  <sensor>
    <subtreecom name="com_pos" body="pelvis"/>
    <subtreelinvel name="com_vel" body="pelvis"/>
    <subtreeangmom name="com_angmom" body="pelvis"/>
    <force name="l_ankle_force" site="l_ankle"/>
    <torque name="l_ankle_torque" site="l_ankle"/>
    <force name="r_ankle_force" site="r_ankle"/>
    <torque name="r_ankle_torque" site="r_ankle"/>
    <framepos name="pelvis_pos" objtype="site" objname="pelvis_site"/>
    <framequat name="pelvis_quat" objtype="site" objname="pelvis_site"/>
    <framepos name="l_ankle_pos" objtype="site" objname="l_ankle"/>
    <framepos name="r_ankle_pos" objtype="site" objname="r_ankle"/>
    <framequat name="l_foot_quat" objtype="site" objname="l_ankle"/>
    <framequat name="r_foot_quat" objtype="site" objname="r_ankle"/>
    <gyro name="pelvis_gyro" site="pelvis_site"/>
    <!-- encoders of the joints an arm drive moves (robot.DRIVE_JOINTS), angle then rate -->
    <jointpos name="l_shoulder_p_q" joint="l_shoulder_p"/>
    <jointpos name="l_shoulder_r_q" joint="l_shoulder_r"/>
    <jointpos name="l_shoulder_y_q" joint="l_shoulder_y"/>
    <jointpos name="l_elbow_q" joint="l_elbow"/>
    <jointpos name="r_shoulder_p_q" joint="r_shoulder_p"/>
    <jointpos name="r_shoulder_r_q" joint="r_shoulder_r"/>
    <jointpos name="r_shoulder_y_q" joint="r_shoulder_y"/>
    <jointpos name="r_elbow_q" joint="r_elbow"/>
    <jointpos name="waist_p_q" joint="waist_p"/>
    <jointvel name="l_shoulder_p_qd" joint="l_shoulder_p"/>
    <jointvel name="l_shoulder_r_qd" joint="l_shoulder_r"/>
    <jointvel name="l_shoulder_y_qd" joint="l_shoulder_y"/>
    <jointvel name="l_elbow_qd" joint="l_elbow"/>
    <jointvel name="r_shoulder_p_qd" joint="r_shoulder_p"/>
    <jointvel name="r_shoulder_r_qd" joint="r_shoulder_r"/>
    <jointvel name="r_shoulder_y_qd" joint="r_shoulder_y"/>
    <jointvel name="r_elbow_qd" joint="r_elbow"/>
    <jointvel name="waist_p_qd" joint="waist_p"/>
  </sensor>
</mujoco>
