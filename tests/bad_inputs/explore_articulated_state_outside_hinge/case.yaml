stage: explore
about: a door state beyond its hinge's range in the MJCF
files:
- path: '{tmp}/glasshouse'
  from: '{glasshouse_scene}'
- path: '{tmp}/glasshouse/scene.yaml'
  edits:
  - replace:
    - - 'states: {closed: 0.0, open: -1.5}'
      - 'states: {closed: 0.0, open: -1.7}'
args:
- '{tmp}/glasshouse'
- --out
- '{out}'
- --budget
- 200
exit: 3
message:
- '{tmp}/glasshouse/scene.yaml'
- objects.door1.states.open
- '-1.7'
- door1_hinge
- '[-1.5, 0]'
absent:
- '{out}'
