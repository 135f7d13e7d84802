stage: explore
about: a zone is a list of site names
files:
- {path: '{tmp}/phone', from: '{phone_scene}'}
- path: '{tmp}/phone/scene.yaml'
  edits:
  - replace:
    - ['zone: c_zone', 'zone: [c_zone]']
args: ['{tmp}/phone', --out, '{out}', --budget, 200]
exit: 3
message:
- '{tmp}/phone/scene.yaml'
- objects.c.zone
- "did you mean 'c_zone'"
absent: ['{out}']
