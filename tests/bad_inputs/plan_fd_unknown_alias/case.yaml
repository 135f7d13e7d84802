stage: plan
about: --fd-alias that Fast Downward does not know
copy: [call_all/domain.pddl, call_all/problem.pddl, call_all/merge.json]
files: []
args: ['{run}/call_all/domain.pddl', --out, '{out}', --fd-alias, no-such-alias]
exit: 2
message:
- --fd-alias
- "'no-such-alias'"
absent: ['{out}']
unchanged: ['{run}']
