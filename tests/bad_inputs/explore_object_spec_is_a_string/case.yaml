stage: explore
about: an object is given as a bare word
files:
- {path: '{tmp}/phone', from: '{phone_scene}'}
- path: '{tmp}/phone/scene.yaml'
  edits:
  - replace:
    - ['key2: {kind: switch, zone: key2_zone}', 'key2: switch']
args: ['{tmp}/phone', --out, '{out}', --budget, 200]
exit: 3
message: ['{tmp}/phone/scene.yaml', objects.key2, mapping]
absent: ['{out}']
