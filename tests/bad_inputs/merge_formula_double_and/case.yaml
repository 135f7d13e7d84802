stage: merge
about: "a precondition with 'and and'"
copy: [kb_m.json, call_all/domain.pddl, call_all/problem.pddl, call_all/merge.json]
files:
- path: '{tmp}/kb/phone.yaml'
  from: '{phone_kb}'
  edits:
  - replace:
    - ['pre: locked and key1_pushed and key2_pushed', 'pre: locked and and key1_pushed']
- {path: '{tmp}/kb/phone.tasks.yaml', from: '{phone_tasks}'}
args: ['{run}/kb_m.json', --kb, '{tmp}/kb/phone.yaml', --task, call_all, --out, '{run}/call_all']
exit: 3
message:
- '{tmp}/kb/phone.yaml'
- rules[2].pre
- column 12
- "'and'"
unchanged: ['{run}']
