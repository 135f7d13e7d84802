stage: merge
about: "a proposition named like merge's complements"
copy: [kb_m.json]
files:
- path: '{tmp}/kb/phone.yaml'
  from: '{phone_kb}'
  edits:
  - replace:
    - - "  locked: the keypad refuses numbers and calls\n"
      - "  locked: the keypad refuses numbers and calls\n  not_here: reserved\n"
- {path: '{tmp}/kb/phone.tasks.yaml', from: '{phone_tasks}'}
args: ['{run}/kb_m.json', --kb, '{tmp}/kb/phone.yaml', --task, call_all, --out, '{out}']
exit: 3
message: ['{tmp}/kb/phone.yaml', propositions.not_here, reserved]
absent: ['{out}']
