stage: plan
about: --depth given to Fast Downward, with the factored planner's default value
copy: [call_all/domain.pddl, call_all/problem.pddl, call_all/merge.json]
files: []
args: ['{run}/call_all/domain.pddl', --out, '{out}', --depth, 8]
exit: 2
message: [--depth, --planner factored]
absent: ['{out}']
unchanged: ['{run}']
