<!-- written by cpmp init from example-robot-data's ur5_robot.urdf, then edited by hand (scenes/ur5/README.md): the robot on robot_mount (move it with its pos), a floor; add your obstacles, buttons (sites) and doors to worldbody (docs/robots.md) -->
<mujoco model="ur5">
  <compiler angle="radian" meshdir="meshes" texturedir="meshes" boundmass="1e-06" boundinertia="1e-09" />
  <visual>
    <global offwidth="1280" offheight="960" />
  </visual>
  <asset>
    <mesh name="base" content_type="model/stl" file="base.stl" />
    <mesh name="shoulder" content_type="model/stl" file="shoulder.stl" />
    <mesh name="upperarm" content_type="model/stl" file="upperarm.stl" />
    <mesh name="forearm" content_type="model/stl" file="forearm.stl" />
    <mesh name="wrist1" content_type="model/stl" file="wrist1.stl" />
    <mesh name="wrist2" content_type="model/stl" file="wrist2.stl" />
    <mesh name="wrist3" content_type="model/stl" file="wrist3.stl" />
  </asset>
  <worldbody>
    <geom name="floor" size="3 3 0.1" pos="0 0 -0.0226" type="plane" rgba="0.85 0.85 0.85 1" />
    <light pos="0 0 3" />
    <!-- hand-added (scenes/ur5/README.md): a wall with two buttons, a cabinet with a drawer -->
    <geom name="wall" type="box" pos="0.62 -0.1 0.45" size="0.02 0.45 0.45" rgba="0.95 0.93 0.88 1" />
    <geom name="lamp_button" type="box" pos="0.595 0.05 0.5" size="0.005 0.04 0.04" rgba="0.95 0.8 0.1 1" />
    <site name="lamp_zone" type="sphere" pos="0.53 0.05 0.5" size="0.06" rgba="0.95 0.8 0.1 0.3" />
    <geom name="fan_button" type="box" pos="0.595 -0.3 0.5" size="0.005 0.04 0.04" rgba="0.2 0.5 0.95 1" />
    <site name="fan_zone" type="sphere" pos="0.53 -0.3 0.5" size="0.06" rgba="0.2 0.5 0.95 0.3" />
    <geom name="cabinet" type="box" pos="0.3 0.75 0.2" size="0.2 0.15 0.2" rgba="0.6 0.45 0.3 1" />
    <body name="drawer" pos="0.3 0.6 0.28">
      <joint name="drawer_slide" type="slide" axis="0 -1 0" range="0 0.2" />
      <geom name="drawer_front" type="box" pos="0 -0.01 0" size="0.16 0.01 0.06" rgba="0.5 0.35 0.2 1" />
      <geom name="drawer_tray" type="box" pos="0 0.12 -0.02" size="0.15 0.12 0.04" rgba="0.5 0.35 0.2 1" />
      <geom name="drawer_knob" type="box" pos="0 -0.03 0" size="0.04 0.01 0.01" rgba="0.2 0.2 0.2 1" />
    </body>
    <site name="drawer_handle" type="sphere" pos="0.3 0.26 0.28" size="0.06" rgba="0.6 0.4 0.2 0.3" />
    <body name="robot_mount" pos="0 0 0">
      <body name="base_link">
        <inertial pos="0 0 0" quat="0.5 0.5 -0.5 0.5" mass="4" diaginertia="0.0072 0.00443333 0.00443333" />
        <geom quat="1 0 0 0" type="mesh" mesh="base" />
        <body name="shoulder_link" pos="0 0 0.089159">
          <inertial pos="0 0 0" mass="3.7" diaginertia="0.0102675 0.0102675 0.00666" />
          <joint name="shoulder_pan_joint" range="-1.6 1.6" actuatorfrcrange="-150 150" />
          <geom type="mesh" mesh="shoulder" />
          <body name="upper_arm_link" pos="0 0.13585 0" quat="0.707107 0 0.707107 0">
            <inertial pos="0 0 0.28" mass="8.393" diaginertia="0.226891 0.226891 0.0151074" />
            <joint name="shoulder_lift_joint" range="-3.1 0" actuatorfrcrange="-150 150" axis="0 1 0" />
            <geom quat="1 0 0 0" type="mesh" mesh="upperarm" />
            <body name="forearm_link" pos="0 -0.1197 0.425">
              <inertial pos="0 0 0.25" mass="2.275" diaginertia="0.0494433 0.0494433 0.004095" />
              <joint name="elbow_joint" range="-2.8 2.8" actuatorfrcrange="-150 150" axis="0 1 0" />
              <geom quat="1 0 0 0" type="mesh" mesh="forearm" />
              <body name="wrist_1_link" pos="0 0 0.39225" quat="0.707107 0 0.707107 0">
                <inertial pos="0 0 0" quat="0.5 0.5 -0.5 0.5" mass="1.219" diaginertia="0.21942 0.111173 0.111173" />
                <joint name="wrist_1_joint" range="-3.1416 3.1416" actuatorfrcrange="-28 28" axis="0 1 0" />
                <geom quat="1 0 0 0" type="mesh" mesh="wrist1" />
                <body name="wrist_2_link" pos="0 0.093 0">
                  <inertial pos="0 0 0" quat="0.5 0.5 -0.5 0.5" mass="1.219" diaginertia="0.21942 0.111173 0.111173" />
                  <joint name="wrist_2_joint" range="-3.1416 3.1416" actuatorfrcrange="-28 28" />
                  <geom pos="3.38813e-21 1.38778e-17 -2.35922e-16" quat="1 0 0 0" type="mesh" mesh="wrist2" />
                  <body name="wrist_3_link" pos="0 0 0.09465">
                    <inertial pos="0 0 0" quat="0.5 0.5 -0.5 0.5" mass="0.1879" diaginertia="0.033822 0.0171365 0.0171365" />
                    <joint name="wrist_3_joint" range="-6.28319 6.28319" actuatorfrcrange="-28 28" axis="0 1 0" />
                    <geom quat="1 0 0 0" type="mesh" mesh="wrist3" />
                    <body name="ee_link" pos="0 0.0823 0" quat="0.707107 0 0 0.707107">
                      <inertial pos="0 0 0" mass="1e-06" diaginertia="1e-09 1e-09 1e-09" />
                      <geom size="0.005 0.005 0.005" pos="-0.01 0 0" type="box" />
                    </body>
                    <body name="tool0" pos="0 0.0823 0" quat="0.707107 -0.707107 0 0">
                      <inertial pos="0 0 0" mass="1e-06" diaginertia="1e-09 1e-09 1e-09" />
                      <site name="ee" size="0.01" rgba="1 0 0 1" />
                    </body>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
        <body name="base" quat="0 0 0 -1">
          <inertial pos="0 0 0" mass="1e-06" diaginertia="1e-09 1e-09 1e-09" />
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>
