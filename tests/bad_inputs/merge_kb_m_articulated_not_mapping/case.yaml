stage: merge
about: an articulated object recorded as a number
copy: [kb_m.json]
files:
- {path: '{tmp}/kb/phone.yaml', from: '{phone_kb}'}
- {path: '{tmp}/kb/phone.tasks.yaml', from: '{phone_tasks}'}
- path: '{run}/kb_m.json'
  edits:
  - json:
      set:
      - path: articulated
        value: {lid: 5}
args: ['{run}/kb_m.json', --kb, '{tmp}/kb/phone.yaml', --task, call_all, --out, '{out}']
exit: 3
message: ['{run}/kb_m.json', articulated, lid]
absent: ['{out}']
