stage: merge
about: an effect setting a proposition the KB does not declare
copy: [kb_m.json]
files:
- path: '{tmp}/kb/phone.yaml'
  from: '{phone_kb}'
  edits:
  - replace:
    - ['eff: [called_b, locked, not selected_b]', 'eff: [called_bb, locked, not selected_b]']
- {path: '{tmp}/kb/phone.tasks.yaml', from: '{phone_tasks}'}
args: ['{run}/kb_m.json', --kb, '{tmp}/kb/phone.yaml', --task, call_all, --out, '{out}']
exit: 3
message:
- '{tmp}/kb/phone.yaml'
- rules[8].eff[0]
- "'called_bb'"
- "did you mean 'called_b'"
absent: ['{out}']
