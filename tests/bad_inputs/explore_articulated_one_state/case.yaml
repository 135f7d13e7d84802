stage: explore
about: a door with a single state
files:
- {path: '{tmp}/glasshouse', from: '{glasshouse_scene}'}
- path: '{tmp}/glasshouse/scene.yaml'
  edits:
  - replace:
    - - |-
        states: {closed: 0.0, open: 1.5}
            initial: closed
            verbs: {closed: close, open: open}
            zone: door3_handle
      - |-
        states: {closed: 0.0}
            initial: closed
            verbs: {closed: close}
            zone: door3_handle
args: ['{tmp}/glasshouse', --out, '{out}', --budget, 200]
exit: 3
message: ['{tmp}/glasshouse/scene.yaml', objects.door3.states, at least two]
absent: ['{out}']
