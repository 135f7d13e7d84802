stage: plan
about: --optimal and --fd-alias together, the alias being the default one
copy: [call_all/domain.pddl, call_all/problem.pddl, call_all/merge.json]
files: []
args: ['{run}/call_all/domain.pddl', --out, '{out}', --optimal, --fd-alias, lama-first]
exit: 2
message: [--optimal, --fd-alias]
absent: ['{out}']
unchanged: ['{run}']
