stage: merge
about: "the home region's state recorded as a string"
copy: [kb_m.json]
files:
- {path: '{tmp}/kb/phone.yaml', from: '{phone_kb}'}
- {path: '{tmp}/kb/phone.tasks.yaml', from: '{phone_tasks}'}
- path: '{run}/kb_m.json'
  edits:
  - json:
      set:
      - {path: regions.0.state, value: closed}
args: ['{run}/kb_m.json', --kb, '{tmp}/kb/phone.yaml', --task, call_all, --out, '{out}']
exit: 3
message: ['{run}/kb_m.json', 'regions[0]', state]
absent: ['{out}']
