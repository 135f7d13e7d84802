stage: partition
about: places whose propositions are not in the domain
copy: [kb_m.json, call_all/domain.pddl, call_all/problem.pddl, call_all/merge.json]
files:
- path: '{tmp}/places.json'
  text: "{\"format\": \"cpmp.places\", \"version\": 1, \"places\": {\"room1\": [\"light1_on\"]}}\n"
args: ['{run}/call_all/domain.pddl', --out, '{out}', --places, '{tmp}/places.json']
exit: 3
message:
- '{tmp}/places.json'
- "'light1_on'"
absent: ['{out}']
unchanged: ['{run}']
