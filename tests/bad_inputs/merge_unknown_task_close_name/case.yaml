stage: merge
about: --task with a typo
copy: [kb_m.json]
files:
- {path: '{tmp}/kb/phone.yaml', from: '{phone_kb}'}
- {path: '{tmp}/kb/phone.tasks.yaml', from: '{phone_tasks}'}
args: ['{run}/kb_m.json', --kb, '{tmp}/kb/phone.yaml', --task, callb, --out, '{out}']
exit: 3
message:
- '{tmp}/kb/phone.tasks.yaml'
- "'callb'"
- "did you mean 'call_b'"
absent: ['{out}']
