stage: merge
about: an action whose events is a string
copy: [kb_m.json]
files:
- {path: '{tmp}/kb/phone.yaml', from: '{phone_kb}'}
- {path: '{tmp}/kb/phone.tasks.yaml', from: '{phone_tasks}'}
- path: '{run}/kb_m.json'
  edits:
  - json:
      set:
      - {path: actions.0.events, value: touching(a)}
args: ['{run}/kb_m.json', --kb, '{tmp}/kb/phone.yaml', --task, call_all, --out, '{out}']
exit: 3
message: ['{run}/kb_m.json', 'actions[0].events']
absent: ['{out}']
