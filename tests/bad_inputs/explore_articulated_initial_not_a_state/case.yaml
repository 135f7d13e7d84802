stage: explore
about: a door whose initial state is not among its states
files:
- {path: '{tmp}/glasshouse', from: '{glasshouse_scene}'}
- path: '{tmp}/glasshouse/scene.yaml'
  edits:
  - replace:
    - - "initial: closed\n    verbs: {closed: close, open: open}\n    zone: door1_handle"
      - "initial: ajar\n    verbs: {closed: close, open: open}\n    zone: door1_handle"
args: ['{tmp}/glasshouse', --out, '{out}', --budget, 200]
exit: 3
message:
- '{tmp}/glasshouse/scene.yaml'
- objects.door1.initial
- "'ajar'"
- "['closed', 'open']"
absent: ['{out}']
