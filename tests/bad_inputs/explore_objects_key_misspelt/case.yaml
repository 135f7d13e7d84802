stage: explore
about: the objects section is called things
files:
- {path: '{tmp}/phone', from: '{phone_scene}'}
- path: '{tmp}/phone/scene.yaml'
  edits:
  - replace:
    - - "objects:\n"
      - "things:\n"
args: ['{tmp}/phone', --out, '{out}', --budget, 200]
exit: 3
message:
- '{tmp}/phone/scene.yaml'
- "unknown key 'things'"
- the scene
absent: ['{out}']
