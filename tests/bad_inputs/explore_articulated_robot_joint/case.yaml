stage: explore
about: "a door hinged on one of the robot's joints"
files:
- {path: '{tmp}/glasshouse', from: '{glasshouse_scene}'}
- path: '{tmp}/glasshouse/scene.yaml'
  edits:
  - replace:
    - ['joint: door3_hinge', 'joint: j2']
args: ['{tmp}/glasshouse', --out, '{out}', --budget, 200]
exit: 3
message:
- '{tmp}/glasshouse/scene.yaml'
- objects.door3.joint
- "'j2'"
- robot
absent: ['{out}']
