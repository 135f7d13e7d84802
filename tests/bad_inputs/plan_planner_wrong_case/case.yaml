stage: plan
about: --planner FD (the choices are lower-case)
copy: [call_all/domain.pddl, call_all/problem.pddl, call_all/merge.json]
files: []
args: ['{run}/call_all/domain.pddl', --out, '{out}', --planner, FD]
exit: 2
message:
- --planner
- "'FD'"
absent: ['{out}']
unchanged: ['{run}']
