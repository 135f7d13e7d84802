stage: decode
about: a step removed from plan.txt; its cost line still says the plan's length
copy: [tree.npz, kb_m.json, call_all/merge.json, call_all/plan.txt, call_all/path.json, call_all/replay.json]
files:
- path: '{run}/call_all/plan.txt'
  edits:
  - delete_lines: [2]
args: ['{run}/call_all/plan.txt', --scene, '{phone_scene}', --kb-m, '{run}/kb_m.json']
exit: 3
message: ['{run}/call_all/plan.txt', 'line {plan_steps}', 'says {plan_steps}', 'has {plan_steps_less_1}', truncated]
unchanged: ['{run}']
