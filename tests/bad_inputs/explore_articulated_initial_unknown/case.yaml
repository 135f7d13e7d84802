stage: explore
about: a door whose initial state is not one of its states
files:
- {path: '{tmp}/glasshouse', from: '{glasshouse_scene}'}
- path: '{tmp}/glasshouse/scene.yaml'
  edits:
  - replace:
    - - "verbs: {closed: close, open: open}\n    zone: door3_handle"
      - "verbs: {closed: close, open: open}\n    zone: door3_handle\n    initial_: x"
args: ['{tmp}/glasshouse', --out, '{out}', --budget, 200]
exit: 3
message:
- '{tmp}/glasshouse/scene.yaml'
- "unknown key 'initial_'"
- objects.door3
absent: ['{out}']
