stage: plan
about: --planner external and no --command
copy: [call_all/domain.pddl, call_all/problem.pddl, call_all/merge.json]
files: []
args: ['{run}/call_all/domain.pddl', --out, '{out}', --planner, external]
exit: 3
message: [--command]
absent: ['{out}']
unchanged: ['{run}']
