stage: merge
about: a task name with a space
copy: [kb_m.json]
files:
- {path: '{tmp}/kb/phone.yaml', from: '{phone_kb}'}
- path: '{tmp}/kb/phone.tasks.yaml'
  text: |
    call all:
      init: [locked]
      goal: called_a
args: ['{run}/kb_m.json', --kb, '{tmp}/kb/phone.yaml', --task, call_all, --out, '{out}']
exit: 3
message:
- '{tmp}/kb/phone.tasks.yaml'
- "'call all'"
absent: ['{out}']
