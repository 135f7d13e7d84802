stage: merge
about: a goal that is a contradiction
copy: [kb_m.json]
files:
- {path: '{tmp}/kb/phone.yaml', from: '{phone_kb}'}
- path: '{tmp}/kb/phone.tasks.yaml'
  from: '{phone_tasks}'
  edits:
  - replace:
    - - "goal: called_b\n"
      - "goal: called_b and not called_b\n"
args: ['{run}/kb_m.json', --kb, '{tmp}/kb/phone.yaml', --task, call_b, --out, '{out}']
exit: 3
message: ['{tmp}/kb/phone.tasks.yaml', call_b.goal, unsatisfiable]
absent: ['{out}']
