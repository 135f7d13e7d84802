stage: merge
about: kb_m.json listing one action name twice
copy: [kb_m.json]
files:
- {path: '{tmp}/kb/phone.yaml', from: '{phone_kb}'}
- {path: '{tmp}/kb/phone.tasks.yaml', from: '{phone_tasks}'}
- path: '{run}/kb_m.json'
  edits:
  - json:
      set:
      - {path: actions.1.name, value: go_free_to_touch_a}
args: ['{run}/kb_m.json', --kb, '{tmp}/kb/phone.yaml', --task, call_all, --out, '{out}']
exit: 3
message: ['{run}/kb_m.json', actions, repeat]
absent: ['{out}']
