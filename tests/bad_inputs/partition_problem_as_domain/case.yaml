stage: partition
about: problem.pddl passed as the domain
copy: [kb_m.json, call_all/domain.pddl, call_all/problem.pddl, call_all/merge.json]
files: []
args: ['{run}/call_all/problem.pddl', --out, '{out}']
exit: 3
message: ['{run}/call_all/problem.pddl', domain]
absent: ['{out}']
unchanged: ['{run}']
