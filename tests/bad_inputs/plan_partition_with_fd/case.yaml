stage: plan
about: --partition given to Fast Downward
copy: [call_all/domain.pddl, call_all/problem.pddl, call_all/merge.json]
files: []
args: ['{run}/call_all/domain.pddl', --out, '{out}', --partition, '{run}/call_all/merge.json']
exit: 2
message: [--partition]
absent: ['{out}']
unchanged: ['{run}']
