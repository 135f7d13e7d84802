stage: explore
about: a door state whose joint value is .nan
files:
- path: '{tmp}/glasshouse'
  from: '{glasshouse_scene}'
- path: '{tmp}/glasshouse/scene.yaml'
  edits:
  - replace:
    - - 'states: {closed: 0.0, open: -1.5}'
      - 'states: {closed: 0.0, open: .nan}'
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
- nan
- finite
absent:
- '{out}'
