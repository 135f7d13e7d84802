stage: plan
about: the external planner exits 1
copy: [call_all/domain.pddl, call_all/problem.pddl, call_all/merge.json]
files: []
args:
- '{run}/call_all/domain.pddl'
- --out
- '{out}'
- --planner
- external
- --command
- "sh -c 'echo planner broke >&2; exit 1' {plan}"
exit: 7
message:
- "external planner 'sh'"
- code 1
- planner broke
absent: ['{out}']
unchanged: ['{run}']
