stage: merge
about: a task starting locked with a number selected
copy: [kb_m.json]
files:
- {path: '{tmp}/kb/phone.yaml', from: '{phone_kb}'}
- path: '{tmp}/kb/phone.tasks.yaml'
  from: '{phone_tasks}'
  edits:
  - replace:
    - - "  init: [locked]\n  goal: called_b"
      - "  init: [locked, selected_b]\n  goal: called_b"
args: ['{run}/kb_m.json', --kb, '{tmp}/kb/phone.yaml', --task, call_b, --out, '{out}']
exit: 3
message: ['{tmp}/kb/phone.tasks.yaml', call_b.init, 'axioms.invariants[3]', '{tmp}/kb/phone.yaml']
absent: ['{out}']
