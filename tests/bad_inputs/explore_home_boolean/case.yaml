stage: explore
about: robot.home holds a YAML boolean where a joint value belongs
files:
- {path: '{tmp}/phone', from: '{phone_scene}'}
- path: '{tmp}/phone/scene.yaml'
  edits:
  - replace:
    - ['home: [0.0, 0.0, 0.0, 0.0, 0.0]', 'home: [true, 0.0, 0.0, 0.0, 0.0]']
args: ['{tmp}/phone', --out, '{out}', --budget, 200]
exit: 3
message: ['{tmp}/phone/scene.yaml', robot.home, 5 numbers]
absent: ['{out}']
