stage: plan
about: the external planner exits 0 without a plan
copy: [call_all/domain.pddl, call_all/problem.pddl, call_all/merge.json]
files: []
args: ['{run}/call_all/domain.pddl', --out, '{out}', --planner, external, --command, 'true {plan}']
exit: 7
message: [wrote no plan]
absent: ['{out}']
unchanged: ['{run}']
