stage: merge
about: two rules fire on the same push and disagree on called_a
copy: [kb_m.json]
files:
- path: '{tmp}/kb/phone.yaml'
  from: '{phone_kb}'
  edits:
  - replace:
    - - "  - name: call_b\n"
      - "  - name: uncall_a\n    on: touching(call)\n    pre: not locked\n    eff: not called_a\n  - name: call_b\n"
- {path: '{tmp}/kb/phone.tasks.yaml', from: '{phone_tasks}'}
args: ['{run}/kb_m.json', --kb, '{tmp}/kb/phone.yaml', --task, call_all, --out, '{out}']
exit: 3
message:
- '{tmp}/kb/phone.yaml'
- "'call_a'"
- "'uncall_a'"
- "'called_a'"
absent: ['{out}']
