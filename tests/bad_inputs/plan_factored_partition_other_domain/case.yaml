stage: plan
about: a partition.json made from another domain
copy: [call_all/domain.pddl, call_all/problem.pddl, call_all/merge.json]
files:
- path: '{tmp}/partition.json'
  text: "{\"format\": \"cpmp.partition\", \"version\": 1, \"inputs\": {\"domain.pddl\": \"0000\"}, \"nodes\": [], \"edges\": []}\n"
args: ['{run}/call_all/domain.pddl', --out, '{out}', --planner, factored, --partition, '{tmp}/partition.json']
exit: 3
message: ['{tmp}/partition.json', another domain]
absent: ['{out}']
unchanged: ['{run}']
