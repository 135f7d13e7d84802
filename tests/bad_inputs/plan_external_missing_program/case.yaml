stage: plan
about: the external planner command does not exist
copy: [call_all/domain.pddl, call_all/problem.pddl, call_all/merge.json]
files: []
args: ['{run}/call_all/domain.pddl', --out, '{out}', --planner, external, --command, 'no-such-planner-xyz {domain} {problem} {plan}']
exit: 7
message:
- "'no-such-planner-xyz'"
absent: ['{out}']
unchanged: ['{run}']
