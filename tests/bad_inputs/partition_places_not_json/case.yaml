stage: partition
about: --places names a text file
copy: [kb_m.json, call_all/domain.pddl, call_all/problem.pddl, call_all/merge.json]
files:
- path: '{tmp}/places.json'
  text: "room1: [a, b]\n"
args: ['{run}/call_all/domain.pddl', --out, '{out}', --places, '{tmp}/places.json']
exit: 3
message: ['{tmp}/places.json', not valid JSON]
absent: ['{out}']
unchanged: ['{run}']
