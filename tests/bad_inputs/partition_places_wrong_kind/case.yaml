stage: partition
about: --places names merge.json
copy: [kb_m.json, call_all/domain.pddl, call_all/problem.pddl, call_all/merge.json]
files: []
args: ['{run}/call_all/domain.pddl', --out, '{out}', --places, '{run}/call_all/merge.json']
exit: 3
message:
- '{run}/call_all/merge.json'
- cpmp.places
- "'cpmp.merge'"
absent: ['{out}']
unchanged: ['{run}']
