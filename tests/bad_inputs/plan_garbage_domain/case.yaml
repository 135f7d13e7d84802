stage: plan
about: domain.pddl holds text
copy: [call_all/domain.pddl, call_all/problem.pddl, call_all/merge.json]
files:
- path: '{run}/call_all/domain.pddl'
  edits:
  - {truncate: 0}
  - append: "not pddl at all\n"
args: ['{run}/call_all/domain.pddl', --out, '{out}']
exit: 3
message: ['{run}/call_all/domain.pddl', PDDL]
absent: ['{out}']
unchanged: ['{run}']
