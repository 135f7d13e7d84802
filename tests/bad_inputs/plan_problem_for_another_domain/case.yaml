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
xfail: "unified-planning's reader ignores the problem's (:domain ...) name; Fast Downward's translator then fails (its exit 31) and cpmp exits 7 with 'INFO Planner time' as the message, naming no file"
