stage: merge
about: init naming a derived proposition
copy: [kb_m.json]
files:
- {path: '{tmp}/kb/phone.yaml', from: '{phone_kb}'}
- path: '{tmp}/kb/phone.tasks.yaml'
  text: |
    call_all:
      init: [unlocked]
      goal: called_a
args: ['{run}/kb_m.json', --kb, '{tmp}/kb/phone.yaml', --task, call_all, --out, '{out}']
exit: 3
message:
- '{tmp}/kb/phone.tasks.yaml'
- call_all.init[0]
- "'unlocked' is a derived proposition"
absent: ['{out}']
