stage: explore
about: a door without states
files:
- {path: '{tmp}/glasshouse', from: '{glasshouse_scene}'}
- path: '{tmp}/glasshouse/scene.yaml'
  edits:
  - replace:
    - - "    states: {closed: 0.0, open: -1.5}\n"
      - ''
args: ['{tmp}/glasshouse', --out, '{out}', --budget, 200]
exit: 3
message:
- '{tmp}/glasshouse/scene.yaml'
- "missing key 'states'"
- objects.door1
absent: ['{out}']
