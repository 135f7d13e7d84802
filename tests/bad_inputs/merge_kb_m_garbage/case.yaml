stage: merge
about: kb_m.json holds text
copy: [kb_m.json, call_all/domain.pddl, call_all/problem.pddl, call_all/merge.json]
files:
- {path: '{tmp}/kb/phone.yaml', from: '{phone_kb}'}
- {path: '{tmp}/kb/phone.tasks.yaml', from: '{phone_tasks}'}
- path: '{run}/kb_m.json'
  edits:
  - {truncate: 0}
  - append: "hello\n"
args: ['{run}/kb_m.json', --kb, '{tmp}/kb/phone.yaml', --task, call_all, --out, '{run}/call_all']
exit: 3
message: ['{run}/kb_m.json', not valid JSON]
unchanged: ['{run}']
