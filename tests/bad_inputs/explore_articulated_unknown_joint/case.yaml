stage: explore
about: a door names a hinge the MJCF does not have
files:
- {path: '{tmp}/glasshouse', from: '{glasshouse_scene}'}
- path: '{tmp}/glasshouse/scene.yaml'
  edits:
  - replace:
    - ['joint: door1_hinge', 'joint: door1_hing']
args: ['{tmp}/glasshouse', --out, '{out}', --budget, 200]
exit: 3
message:
- '{tmp}/glasshouse/scene.yaml'
- objects.door1.joint
- "'door1_hing'"
- "did you mean 'door1_hinge'"
absent: ['{out}']
