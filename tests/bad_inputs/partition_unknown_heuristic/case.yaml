stage: partition
about: --heuristic best
copy: [kb_m.json, call_all/domain.pddl, call_all/problem.pddl, call_all/merge.json]
files: []
args: ['{run}/call_all/domain.pddl', --out, '{out}', --heuristic, best]
exit: 2
message:
- --heuristic
- "'best'"
absent: ['{out}']
unchanged: ['{run}']
