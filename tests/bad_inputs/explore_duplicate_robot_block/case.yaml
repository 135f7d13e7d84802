stage: explore
about: a second robot block with one joint after the first
files:
- path: '{tmp}/phone'
  from: '{phone_scene}'
- path: '{tmp}/phone/scene.yaml'
  edits:
  - append: "robot:\n  joints: [j1]\n  end_effector: ee\n  home: [0.0]\n"
args:
- '{tmp}/phone'
- --out
- '{out}'
- --budget
- 200
exit: 3
message:
- '{tmp}/phone/scene.yaml'
- duplicate key 'robot'
- first at line
absent:
- '{out}'
