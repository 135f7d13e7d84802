stage: plan
about: --time-limit 0
copy: [call_all/domain.pddl, call_all/problem.pddl, call_all/merge.json]
files: []
args: ['{run}/call_all/domain.pddl', --out, '{out}', --time-limit, 0]
exit: 3
message: [--time-limit, positive]
absent: ['{out}']
unchanged: ['{run}']
