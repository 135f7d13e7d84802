stage: plan
about: --partition names a file that is not JSON
copy: [call_all/domain.pddl, call_all/problem.pddl, call_all/merge.json]
files:
- path: '{tmp}/partition.json'
  text: "nodes: []\n"
args: ['{run}/call_all/domain.pddl', --out, '{out}', --planner, factored, --partition, '{tmp}/partition.json']
exit: 3
message: ['{tmp}/partition.json', JSON]
absent: ['{out}']
unchanged: ['{run}']
