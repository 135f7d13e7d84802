stage: explore
about: objects is a list of names instead of a mapping
files:
- {path: '{tmp}/phone', from: '{phone_scene}'}
- path: '{tmp}/phone/scene.yaml'
  edits:
  - replace:
    - - |
        objects:
          key1: {kind: switch, zone: key1_zone}
          key2: {kind: switch, zone: key2_zone}
          unlock: {kind: switch, zone: unlock_zone}
          lock: {kind: switch, zone: lock_zone}
          a: {kind: switch, zone: a_zone}
          b: {kind: switch, zone: b_zone}
          c: {kind: switch, zone: c_zone}
          call: {kind: switch, zone: call_zone}
      - "objects: [key1, key2]\n"
args: ['{tmp}/phone', --out, '{out}', --budget, 200]
exit: 3
message:
- '{tmp}/phone/scene.yaml'
- "'objects' must be a mapping"
- list
absent: ['{out}']
