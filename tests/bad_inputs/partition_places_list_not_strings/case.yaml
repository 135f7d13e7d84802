stage: partition
about: a place mapped to numbers
copy: [kb_m.json, call_all/domain.pddl, call_all/problem.pddl, call_all/merge.json]
files:
- path: '{tmp}/places.json'
  text: "{\"format\": \"cpmp.places\", \"version\": 1, \"places\": {\"room1\": [1, 2]}}\n"
args: ['{run}/call_all/domain.pddl', --out, '{out}', --places, '{tmp}/places.json']
exit: 3
message: ['{tmp}/places.json', places.room1]
absent: ['{out}']
unchanged: ['{run}']
