stage: explore
about: robot has a key scene.yaml does not define
files:
- {path: '{tmp}/phone', from: '{phone_scene}'}
- path: '{tmp}/phone/scene.yaml'
  edits:
  - replace:
    - - "end_effector: ee\n"
      - "end_effector: ee\n  speed: 2\n"
args: ['{tmp}/phone', --out, '{out}', --budget, 200]
exit: 3
message:
- '{tmp}/phone/scene.yaml'
- "unknown key 'speed'"
- "'robot'"
absent: ['{out}']
