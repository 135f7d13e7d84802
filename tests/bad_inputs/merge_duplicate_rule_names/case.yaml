stage: merge
about: two rules named call_a
copy: [kb_m.json]
files:
- path: '{tmp}/kb/phone.yaml'
  from: '{phone_kb}'
  edits:
  - replace:
    - - "- name: call_b\n"
      - "- name: call_a\n"
- {path: '{tmp}/kb/phone.tasks.yaml', from: '{phone_tasks}'}
args: ['{run}/kb_m.json', --kb, '{tmp}/kb/phone.yaml', --task, call_all, --out, '{out}']
exit: 3
message:
- '{tmp}/kb/phone.yaml'
- rules[8].name
- "duplicate rule name 'call_a'"
- rules[7]
absent: ['{out}']
