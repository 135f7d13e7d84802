stage: explore
about: robot.home holds a word
files:
- {path: '{tmp}/phone', from: '{phone_scene}'}
- path: '{tmp}/phone/scene.yaml'
  edits:
  - replace:
    - ['home: [0.0, 0.0, 0.0, 0.0, 0.0]', 'home: [0.0, 0.0, zero, 0.0, 0.0]']
args: ['{tmp}/phone', --out, '{out}', --budget, 200]
exit: 3
message: ['{tmp}/phone/scene.yaml', robot.home, 5 numbers]
absent: ['{out}']
