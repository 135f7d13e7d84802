stage: merge
about: an invariant with an unclosed parenthesis
copy: [kb_m.json]
files:
- path: '{tmp}/kb/phone.yaml'
  from: '{phone_kb}'
  edits:
  - replace:
    - ['- not locked or not (selected_a or selected_b or selected_c)', '- not locked or not (selected_a or selected_b or selected_c']
- {path: '{tmp}/kb/phone.tasks.yaml', from: '{phone_tasks}'}
args: ['{run}/kb_m.json', --kb, '{tmp}/kb/phone.yaml', --task, call_all, --out, '{out}']
exit: 3
message:
- '{tmp}/kb/phone.yaml'
- axioms.invariants[3]
- "')'"
- column 58
- the end
absent: ['{out}']
