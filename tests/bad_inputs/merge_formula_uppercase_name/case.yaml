stage: merge
about: a derived definition naming a proposition in capitals
copy: [kb_m.json]
files:
- path: '{tmp}/kb/phone.yaml'
  from: '{phone_kb}'
  edits:
  - replace:
    - ['unlocked: not locked', 'unlocked: not Locked']
- {path: '{tmp}/kb/phone.tasks.yaml', from: '{phone_tasks}'}
args: ['{run}/kb_m.json', --kb, '{tmp}/kb/phone.yaml', --task, call_all, --out, '{out}']
exit: 3
message:
- '{tmp}/kb/phone.yaml'
- axioms.derived.unlocked
- "'Locked'"
- column 5
absent: ['{out}']
