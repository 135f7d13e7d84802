stage: explore
about: a state name that is not a lowercase identifier
files:
- {path: '{tmp}/glasshouse', from: '{glasshouse_scene}'}
- path: '{tmp}/glasshouse/scene.yaml'
  edits:
  - replace:
    - - "states: {closed: 0.0, open: -1.5}\n    initial: closed\n    verbs: {closed: close, open: open}"
      - "states: {closed: 0.0, Open: -1.5}\n    initial: closed\n    verbs: {closed: close}"
args: ['{tmp}/glasshouse', --out, '{out}', --budget, 200]
exit: 3
message:
- '{tmp}/glasshouse/scene.yaml'
- objects.door1.states
- "'Open'"
absent: ['{out}']
