stage: merge
about: a KB file in Latin-1
copy: [kb_m.json]
files:
- path: '{tmp}/kb/phone.yaml'
  from: '{phone_kb}'
  edits:
  - {append_bytes: 2320636166e90a}
- {path: '{tmp}/kb/phone.tasks.yaml', from: '{phone_tasks}'}
args: ['{run}/kb_m.json', --kb, '{tmp}/kb/phone.yaml', --task, call_all, --out, '{out}']
exit: 3
message: ['{tmp}/kb/phone.yaml', not UTF-8]
absent: ['{out}']
