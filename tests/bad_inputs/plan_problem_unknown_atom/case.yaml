stage: plan
about: "the problem's init names a predicate the domain lacks"
copy: [call_all/domain.pddl, call_all/problem.pddl, call_all/merge.json]
files:
- path: '{run}/call_all/problem.pddl'
  edits:
  - replace:
    - - "    (locked)\n"
      - "    (locked)\n    (flying)\n"
args: ['{run}/call_all/domain.pddl', --out, '{out}']
exit: 3
message: ['{run}/call_all/problem.pddl', flying]
absent: ['{out}']
unchanged: ['{run}']
