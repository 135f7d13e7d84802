# written by cpmp init from example-robot-data's ur5_robot.urdf (end-effector link tool0), then edited by hand
# (scenes/ur5/README.md): wrist_3 left out (it turns the flange about the site), a ready pose as home, objects.
name: ur5
mjcf: scene.xml
robot:
  joints:
    - shoulder_pan_joint  # [-1.6, 1.6] (hand-narrowed from [-6.2832, 6.2832])
    - shoulder_lift_joint  # [-3.1, 0.0] (from [-6.2832, 6.2832]: the upper arm stays above the shoulder)
    - elbow_joint  # [-2.8, 2.8] (from [-3.1416, 3.1416])
    - wrist_1_joint  # [-3.1416, 3.1416] (from [-6.2832, 6.2832])
    - wrist_2_joint  # [-3.1416, 3.1416] (from [-6.2832, 6.2832])
  end_effector: ee
  home: [0.0, -1.57, 1.57, -1.57, -1.57]
  max_velocity: [3.15, 3.15, 3.15, 3.2, 3.2]  # the URDF's <limit velocity>
objects:
  lamp: {kind: switch, zone: lamp_zone}
  fan: {kind: switch, zone: fan_zone}
  drawer:
    kind: articulated
    joint: drawer_slide
    states: {closed: 0.0, open: 0.2}
    initial: closed
    verbs: {closed: close, open: open}
    zone: drawer_handle
# self-collision matrix: 21 link pairs MuJoCo tests, 18 checked, 3 ignored (10000 random configurations; docs/robots.md)
ignore_contacts:
  - [base_link, shoulder_link]  # adjacent
  - [ee_link, wrist_1_link]  # never
  - [wrist_1_link, wrist_3_link]  # never
