stage: plan
about: --time-limit nan
copy: [call_all/domain.pddl, call_all/problem.pddl, call_all/merge.json]
files: []
args: ['{run}/call_all/domain.pddl', --out, '{out}', --time-limit, nan]
exit: 3
message: [--time-limit, nan]
absent: ['{out}']
unchanged: ['{run}']
