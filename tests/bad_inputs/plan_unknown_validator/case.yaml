stage: plan
about: --validator val (not one of planning.VALIDATORS)
copy: [call_all/domain.pddl, call_all/problem.pddl, call_all/merge.json]
files: []
args: ['{run}/call_all/domain.pddl', --out, '{out}', --validator, val]
exit: 2
message: [--validator, "'val'", "'auto'"]
absent: ['{out}']
unchanged: ['{run}']
