stage: explore
about: robot.home with a .nan joint value
files:
- path: '{tmp}/phone'
  from: '{phone_scene}'
- path: '{tmp}/phone/scene.yaml'
  edits:
  - replace:
    - - 'home: [0.0, 0.0, 0.0, 0.0, 0.0]'
      - 'home: [0.0, .nan, 0.0, 0.0, 0.0]'
args:
- '{tmp}/phone'
- --out
- '{out}'
- --budget
- 200
exit: 3
message:
- '{tmp}/phone/scene.yaml'
- robot.home[1]
- finite
absent:
- '{out}'
