stage: merge
about: an effect list making locked both true and false
copy: [kb_m.json]
files:
- path: '{tmp}/kb/phone.yaml'
  from: '{phone_kb}'
  edits:
  - replace:
    - ['eff: [locked, not selected_a, not selected_b, not selected_c]', 'eff: [locked, not locked]']
- {path: '{tmp}/kb/phone.tasks.yaml', from: '{phone_tasks}'}
args: ['{run}/kb_m.json', --kb, '{tmp}/kb/phone.yaml', --task, call_all, --out, '{out}']
exit: 3
message:
- '{tmp}/kb/phone.yaml'
- rules[3].eff
- "'locked' both true and false"
absent: ['{out}']
