stage: plan
about: "the external planner's plan names an action the domain lacks"
copy: [call_all/domain.pddl, call_all/problem.pddl, call_all/merge.json]
files: []
args:
- '{run}/call_all/domain.pddl'
- --out
- '{out}'
- --planner
- external
- --command
- "sh -c 'echo \"(fly_away)\" > \"$0\"' {plan}"
exit: 7
message:
- '{run}/call_all/problem.pddl'
- "'fly_away'"
absent: ['{out}']
unchanged: ['{run}']
