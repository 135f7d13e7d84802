stage: merge
about: init listing locked twice
copy: [kb_m.json]
files:
- {path: '{tmp}/kb/phone.yaml', from: '{phone_kb}'}
- path: '{tmp}/kb/phone.tasks.yaml'
  text: |
    call_all:
      init: [locked, locked]
      goal: called_a
args: ['{run}/kb_m.json', --kb, '{tmp}/kb/phone.yaml', --task, call_all, --out, '{out}']
exit: 3
message:
- '{tmp}/kb/phone.tasks.yaml'
- call_all.init[1]
- "'locked' is listed twice"
absent: ['{out}']
