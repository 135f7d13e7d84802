stage: explore
about: two unknown top-level keys, one of them a number
files:
- {path: '{tmp}/phone', from: '{phone_scene}'}
- path: '{tmp}/phone/scene.yaml'
  edits:
  - replace:
    - - "name: phone\n"
      - |
        name: phone
        1: one
        colour: red
args: ['{tmp}/phone', --out, '{out}', --budget, 200]
exit: 3
message: ['{tmp}/phone/scene.yaml', unknown key, the scene]
absent: ['{out}']
