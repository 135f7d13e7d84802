stage: plan
about: the external planner writes garbage
copy: [call_all/domain.pddl, call_all/problem.pddl, call_all/merge.json]
files: []
args:
- '{run}/call_all/domain.pddl'
- --out
- '{out}'
- --planner
- external
- --command
- "sh -c 'echo hello > \"$0\"' {plan}"
exit: 7
message:
- "'hello'"
- line 1
absent: ['{out}']
unchanged: ['{run}']
