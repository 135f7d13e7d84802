stage: explore
about: robot.home holds .nan
files:
- {path: '{tmp}/phone', from: '{phone_scene}'}
- path: '{tmp}/phone/scene.yaml'
  edits:
  - replace:
    - ['home: [0.0, 0.0, 0.0, 0.0, 0.0]', 'home: [0.0, .nan, 0.0, 0.0, 0.0]']
args: ['{tmp}/phone', --out, '{out}', --budget, 200]
exit: 3
message:
- '{tmp}/phone/scene.yaml'
- robot.home
- "'j2'"
absent: ['{out}']
