stage: merge
about: rules given as a mapping
copy: [kb_m.json]
files:
- path: '{tmp}/kb/phone.yaml'
  text: |
    name: k
    propositions: {p: a proposition}
    rules: {push: {on: touching(key1), eff: p}}
- path: '{tmp}/kb/phone.tasks.yaml'
  text: "t: {init: [], goal: p}\n"
args: ['{run}/kb_m.json', --kb, '{tmp}/kb/phone.yaml', --task, t, --out, '{out}']
exit: 3
message: ['{tmp}/kb/phone.yaml', rules, list of rules]
absent: ['{out}']
