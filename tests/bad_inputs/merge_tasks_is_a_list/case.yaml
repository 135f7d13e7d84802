stage: merge
about: a tasks file that is a list
copy: [kb_m.json]
files:
- {path: '{tmp}/kb/phone.yaml', from: '{phone_kb}'}
- path: '{tmp}/kb/phone.tasks.yaml'
  text: "- call_all\n- call_b\n"
args: ['{run}/kb_m.json', --kb, '{tmp}/kb/phone.yaml', --task, call_all, --out, '{out}']
exit: 3
message: ['{tmp}/kb/phone.tasks.yaml', expected a mapping task name]
absent: ['{out}']
