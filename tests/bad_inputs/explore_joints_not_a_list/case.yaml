stage: explore
about: robot.joints is one string
files:
- {path: '{tmp}/phone', from: '{phone_scene}'}
- path: '{tmp}/phone/scene.yaml'
  edits:
  - replace:
    - ['joints: [j1, j2, j3, j4, j5]', 'joints: j1']
args: ['{tmp}/phone', --out, '{out}', --budget, 200]
exit: 3
message: ['{tmp}/phone/scene.yaml', robot.joints, list]
absent: ['{out}']
