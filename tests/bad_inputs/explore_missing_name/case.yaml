stage: explore
about: the scene has no name
files:
- {path: '{tmp}/phone', from: '{phone_scene}'}
- path: '{tmp}/phone/scene.yaml'
  edits:
  - replace:
    - - "name: phone\n"
      - ''
args: ['{tmp}/phone', --out, '{out}', --budget, 200]
exit: 3
message:
- '{tmp}/phone/scene.yaml'
- "missing key 'name'"
absent: ['{out}']
