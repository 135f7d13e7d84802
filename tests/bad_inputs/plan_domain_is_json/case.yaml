stage: plan
about: merge.json passed as the domain
copy: [call_all/domain.pddl, call_all/problem.pddl, call_all/merge.json]
files: []
args: ['{run}/call_all/merge.json', '{run}/call_all/problem.pddl', --out, '{out}']
exit: 3
message: ['{run}/call_all/merge.json', PDDL]
absent: ['{out}']
unchanged: ['{run}']
