stage: merge
about: a tasks file naming call_all twice
copy:
- kb_m.json
files:
- path: '{tmp}/kb/phone.yaml'
  from: '{phone_kb}'
- path: '{tmp}/kb/phone.tasks.yaml'
  from: '{phone_tasks}'
  edits:
  - append: "call_all:\n  init: [locked]\n  goal: called_a\n"
args:
- '{run}/kb_m.json'
- --kb
- '{tmp}/kb/phone.yaml'
- --task
- call_all
- --out
- '{out}'
exit: 3
message:
- '{tmp}/kb/phone.tasks.yaml'
- duplicate key 'call_all'
- first at line
absent:
- '{out}'
