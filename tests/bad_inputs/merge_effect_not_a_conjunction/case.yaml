stage: merge
about: an effect that is a disjunction
copy: [kb_m.json, call_all/domain.pddl, call_all/problem.pddl, call_all/merge.json]
files:
- path: '{tmp}/kb/phone.yaml'
  from: '{phone_kb}'
  edits:
  - replace:
    - ['eff: key1_pushed', 'eff: key1_pushed or key2_pushed']
- {path: '{tmp}/kb/phone.tasks.yaml', from: '{phone_tasks}'}
args: ['{run}/kb_m.json', --kb, '{tmp}/kb/phone.yaml', --task, call_all, --out, '{run}/call_all']
exit: 3
message:
- '{tmp}/kb/phone.yaml'
- rules[0].eff
- conjunction of literals
- "'key1_pushed or key2_pushed'"
unchanged: ['{run}']
