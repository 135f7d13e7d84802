stage: plan
about: a command template with an unclosed quote
copy: [call_all/domain.pddl, call_all/problem.pddl, call_all/merge.json]
files: []
args:
- '{run}/call_all/domain.pddl'
- --out
- '{out}'
- --planner
- external
- --command
- "sh -c 'echo {plan}"
exit: 3
message: [--command, quotation]
absent: ['{out}']
unchanged: ['{run}']
