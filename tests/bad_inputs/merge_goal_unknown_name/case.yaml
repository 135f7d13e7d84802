stage: merge
about: a goal naming a proposition the KB does not have
copy: [kb_m.json, call_all/domain.pddl, call_all/problem.pddl, call_all/merge.json]
files:
- {path: '{tmp}/kb/phone.yaml', from: '{phone_kb}'}
- path: '{tmp}/kb/phone.tasks.yaml'
  from: '{phone_tasks}'
  edits:
  - replace:
    - - "goal: called_b\n"
      - "goal: called_bee\n"
args: ['{run}/kb_m.json', --kb, '{tmp}/kb/phone.yaml', --task, call_b, --out, '{run}/call_all']
exit: 3
message:
- '{tmp}/kb/phone.tasks.yaml'
- call_b.goal
- "'called_bee'"
- "did you mean 'called_b'"
unchanged: ['{run}']
