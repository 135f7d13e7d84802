stage: show
about: problem.pddl cut in half
copy: [call_all/problem.pddl]
files:
- path: '{run}/call_all/problem.pddl'
  edits:
  - {truncate: 0.5}
args: ['{run}/call_all/problem.pddl']
exit: 3
message: ['{run}/call_all/problem.pddl']
unchanged: ['{run}']
