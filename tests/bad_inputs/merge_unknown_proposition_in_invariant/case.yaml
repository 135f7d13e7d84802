stage: merge
about: an invariant naming a misspelt proposition
copy: [kb_m.json]
files:
- path: '{tmp}/kb/phone.yaml'
  from: '{phone_kb}'
  edits:
  - replace:
    - - "- not selected_a or not selected_b\n"
      - "- not selectd_a or not selected_b\n"
- {path: '{tmp}/kb/phone.tasks.yaml', from: '{phone_tasks}'}
args: ['{run}/kb_m.json', --kb, '{tmp}/kb/phone.yaml', --task, call_all, --out, '{out}']
exit: 3
message:
- '{tmp}/kb/phone.yaml'
- axioms.invariants[0]
- "'selectd_a'"
- "did you mean 'selected_a'"
absent: ['{out}']
