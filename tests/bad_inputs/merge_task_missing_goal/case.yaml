stage: merge
about: a task without a goal
copy: [kb_m.json]
files:
- {path: '{tmp}/kb/phone.yaml', from: '{phone_kb}'}
- path: '{tmp}/kb/phone.tasks.yaml'
  text: "call_all:\n  init: [locked]\n"
args: ['{run}/kb_m.json', --kb, '{tmp}/kb/phone.yaml', --task, call_all, --out, '{out}']
exit: 3
message:
- '{tmp}/kb/phone.tasks.yaml'
- call_all
- "missing key 'goal'"
absent: ['{out}']
