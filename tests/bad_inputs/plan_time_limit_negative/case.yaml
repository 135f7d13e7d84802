stage: plan
about: --time-limit -5
copy: [call_all/domain.pddl, call_all/problem.pddl, call_all/merge.json]
files: []
args: ['{run}/call_all/domain.pddl', --out, '{out}', --time-limit, -5]
exit: 3
message: [--time-limit, '-5']
absent: ['{out}']
unchanged: ['{run}']
