stage: explore
about: end_effector names a geom, not a site
files:
- {path: '{tmp}/phone', from: '{phone_scene}'}
- path: '{tmp}/phone/scene.yaml'
  edits:
  - replace:
    - ['end_effector: ee', 'end_effector: link5_g']
args: ['{tmp}/phone', --out, '{out}', --budget, 200]
exit: 3
message:
- '{tmp}/phone/scene.yaml'
- robot.end_effector
- "'link5_g'"
- "'ee'"
absent: ['{out}']
