stage: explore
about: a door whose open and closed states have the same joint value
files:
- path: '{tmp}/glasshouse'
  from: '{glasshouse_scene}'
- path: '{tmp}/glasshouse/scene.yaml'
  edits:
  - replace:
    - - 'states: {closed: 0.0, open: -1.5}'
      - 'states: {closed: 0.0, open: 0.0}'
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
- state 'closed'
absent:
- '{out}'
