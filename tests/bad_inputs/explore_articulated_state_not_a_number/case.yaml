stage: explore
about: a door state whose joint value is a word
files:
- {path: '{tmp}/glasshouse', from: '{glasshouse_scene}'}
- path: '{tmp}/glasshouse/scene.yaml'
  edits:
  - replace:
    - - |-
        states: {closed: 0.0, open: 1.5}
            initial: closed
            verbs: {closed: close, open: open}
            zone: door2_handle
      - |-
        states: {closed: 0.0, open: wide}
            initial: closed
            verbs: {closed: close, open: open}
            zone: door2_handle
args: ['{tmp}/glasshouse', --out, '{out}', --budget, 200]
exit: 3
message: ['{tmp}/glasshouse/scene.yaml', objects.door2.states.open, number]
absent: ['{out}']
