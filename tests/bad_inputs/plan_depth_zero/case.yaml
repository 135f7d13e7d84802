stage: plan
about: --planner factored --depth 0
copy: [call_all/domain.pddl, call_all/problem.pddl, call_all/merge.json]
files: []
args: ['{run}/call_all/domain.pddl', --out, '{out}', --planner, factored, --depth, 0]
exit: 2
message: [--depth]
absent: ['{out}']
unchanged: ['{run}']
