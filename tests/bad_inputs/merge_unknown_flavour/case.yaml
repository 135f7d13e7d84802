stage: merge
about: --flavour pddl3
copy: [kb_m.json]
files:
- {path: '{tmp}/kb/phone.yaml', from: '{phone_kb}'}
- {path: '{tmp}/kb/phone.tasks.yaml', from: '{phone_tasks}'}
args: ['{run}/kb_m.json', --kb, '{tmp}/kb/phone.yaml', --task, call_all, --out, '{out}', --flavour, pddl3]
exit: 2
message:
- --flavour
- "'pddl3'"
absent: ['{out}']
