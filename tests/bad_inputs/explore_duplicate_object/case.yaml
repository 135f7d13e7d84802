stage: explore
about: an object declared twice (YAML 1.1 keeps the second silently)
files:
- path: '{tmp}/phone'
  from: '{phone_scene}'
- path: '{tmp}/phone/scene.yaml'
  edits:
  - replace:
    - - '  a: {kind: switch, zone: a_zone}'
      - "  a: {kind: switch, zone: a_zone}\n  a: {kind: switch, zone: b_zone}"
args:
- '{tmp}/phone'
- --out
- '{out}'
- --budget
- 200
exit: 3
message:
- '{tmp}/phone/scene.yaml'
- line 14
- duplicate key 'a'
- first at line 13
absent:
- '{out}'
