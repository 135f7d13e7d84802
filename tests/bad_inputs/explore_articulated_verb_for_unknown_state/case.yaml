stage: explore
about: verbs names a state the door does not have
files:
- {path: '{tmp}/glasshouse', from: '{glasshouse_scene}'}
- path: '{tmp}/glasshouse/scene.yaml'
  edits:
  - replace:
    - - "verbs: {closed: close, open: open}\n    zone: door2_handle"
      - "verbs: {closed: close, ajar: open}\n    zone: door2_handle"
args: ['{tmp}/glasshouse', --out, '{out}', --budget, 200]
exit: 3
message:
- '{tmp}/glasshouse/scene.yaml'
- objects.door2.verbs
- "['closed', 'open']"
absent: ['{out}']
