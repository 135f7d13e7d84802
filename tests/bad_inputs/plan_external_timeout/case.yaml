stage: plan
about: the external planner outlives --time-limit
copy: [call_all/domain.pddl, call_all/problem.pddl, call_all/merge.json]
files: []
args:
- '{run}/call_all/domain.pddl'
- --out
- '{out}'
- --planner
- external
- --command
- "sh -c 'sleep 30' {plan}"
- --time-limit
- 1
exit: 5
message: [--time-limit, 1 s]
absent: ['{out}']
unchanged: ['{run}']
