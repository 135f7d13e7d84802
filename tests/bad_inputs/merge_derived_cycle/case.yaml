stage: merge
about: derived propositions defined from each other
copy: [kb_m.json]
files:
- path: '{tmp}/kb/phone.yaml'
  from: '{phone_kb}'
  edits:
  - replace:
    - - 'all_called: called_a and called_b and called_c'
      - "all_called: called_a and again\n    again: all_called"
- {path: '{tmp}/kb/phone.tasks.yaml', from: '{phone_tasks}'}
args: ['{run}/kb_m.json', --kb, '{tmp}/kb/phone.yaml', --task, call_all, --out, '{out}']
exit: 3
message: ['{tmp}/kb/phone.yaml', axioms.derived, again -> all_called -> again]
absent: ['{out}']
