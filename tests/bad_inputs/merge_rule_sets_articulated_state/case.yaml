stage: merge
about: "a KB rule that opens an articulated object's lid itself"
copy: [kb_m.json]
files:
- path: '{tmp}/kb/phone.yaml'
  from: '{phone_kb}'
  edits:
  - replace:
    - - "  called_c: number C has been called\n"
      - "  called_c: number C has been called\n  lid_open: the lid is open\n"
    - - "    eff: key1_pushed\n"
      - "    eff: [key1_pushed, lid_open]\n"
- {path: '{tmp}/kb/phone.tasks.yaml', from: '{phone_tasks}'}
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
- '{tmp}/kb/phone.yaml'
- "'push_key1'"
- "'lid_open'"
- articulated
absent: ['{out}']
