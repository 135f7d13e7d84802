stage: plan
about: "--planner 'up:' names no unified-planning engine"
copy: [call_all/domain.pddl, call_all/problem.pddl, call_all/merge.json]
files: []
args: ['{run}/call_all/domain.pddl', --out, '{out}', --planner, 'up:']
exit: 2
message: [--planner, "'up:'", up:NAME]
absent: ['{out}']
unchanged: ['{run}']
