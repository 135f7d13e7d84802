stage: plan
about: an external command with no {plan}
copy: [call_all/domain.pddl, call_all/problem.pddl, call_all/merge.json]
files: []
args: ['{run}/call_all/domain.pddl', --out, '{out}', --planner, external, --command, 'true {domain} {problem}']
exit: 3
message: [--command, '{plan}']
absent: ['{out}']
unchanged: ['{run}']
