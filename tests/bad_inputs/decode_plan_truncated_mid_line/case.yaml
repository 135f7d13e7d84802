stage: decode
about: plan.txt cut in the middle of a line
copy: [tree.npz, kb_m.json, call_all/merge.json, call_all/plan.txt, call_all/path.json, call_all/replay.json]
files:
- path: '{run}/call_all/plan.txt'
  edits:
  - {truncate_mid_line: 10}
args: ['{run}/call_all/plan.txt', --scene, '{phone_scene}', --kb-m, '{run}/kb_m.json']
exit: 3
message: ['{run}/call_all/plan.txt', "expected '(action"]
unchanged: ['{run}']
