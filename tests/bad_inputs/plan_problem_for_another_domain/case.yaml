stage: plan
about: the problem names a domain that is not the one given
copy: [call_all/domain.pddl, call_all/problem.pddl, call_all/merge.json]
files:
- path: '{run}/call_all/problem.pddl'
  edits:
  - replace:
    - ['(:domain cpmp-phone)', '(:domain cpmp-glasshouse)']
args: ['{run}/call_all/domain.pddl', --out, '{out}']
exit: 3
message: ['{run}/call_all/problem.pddl', cpmp-glasshouse]
absent: ['{out}']
unchanged: ['{run}']
