stage: partition
about: domain.pddl cut in half
copy: [kb_m.json, call_all/domain.pddl, call_all/problem.pddl, call_all/merge.json]
files:
- path: '{run}/call_all/domain.pddl'
  edits:
  - {truncate: 0.5}
args: ['{run}/call_all/domain.pddl', --out, '{out}']
exit: 3
message: ['{run}/call_all/domain.pddl']
absent: ['{out}']
unchanged: ['{run}']
