stage: explore
about: a switch object with a key switches do not have
files:
- {path: '{tmp}/phone', from: '{phone_scene}'}
- path: '{tmp}/phone/scene.yaml'
  edits:
  - replace:
    - ['key1: {kind: switch, zone: key1_zone}', 'key1: {kind: switch, zone: key1_zone, colour: red}']
args: ['{tmp}/phone', --out, '{out}', --budget, 200]
exit: 3
message:
- '{tmp}/phone/scene.yaml'
- "unknown key 'colour'"
- objects.key1
absent: ['{out}']
