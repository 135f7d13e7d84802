stage: merge
about: a task whose init opens the lid the scene starts closed
copy: [kb_m.json]
files:
- path: '{tmp}/kb/phone.yaml'
  from: '{phone_kb}'
  edits:
  - replace:
    - - "  called_c: number C has been called\n"
      - "  called_c: number C has been called\n  lid_open: the lid is open\n"
- path: '{tmp}/kb/phone.tasks.yaml'
  from: '{phone_tasks}'
  edits:
  - replace:
    - - "  init: [locked]\n  goal: called_a and called_b and called_c"
      - "  init: [locked, lid_open]\n  goal: called_a and called_b and called_c"
- path: '{run}/kb_m.json'
  edits:
  - json:
      set:
      - path: articulated
        value:
          lid:
            states: [closed, open]
            initial: closed
      - path: regions.0.state
        value: {lid: closed}
args: ['{run}/kb_m.json', --kb, '{tmp}/kb/phone.yaml', --task, call_all, --out, '{out}']
exit: 3
message:
- '{tmp}/kb/phone.tasks.yaml'
- call_all.init
- "'lid_open'"
absent: ['{out}']
