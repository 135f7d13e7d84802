stage: merge
about: a rule setting a derived proposition
copy: [kb_m.json]
files:
- path: '{tmp}/kb/phone.yaml'
  from: '{phone_kb}'
  edits:
  - replace:
    - ['eff: [not locked, not key1_pushed, not key2_pushed]', 'eff: [unlocked, not key1_pushed, not key2_pushed]']
- {path: '{tmp}/kb/phone.tasks.yaml', from: '{phone_tasks}'}
args: ['{run}/kb_m.json', --kb, '{tmp}/kb/phone.yaml', --task, call_all, --out, '{out}']
exit: 3
message:
- '{tmp}/kb/phone.yaml'
- rules[2].eff[0]
- "'unlocked' is a derived proposition"
absent: ['{out}']
