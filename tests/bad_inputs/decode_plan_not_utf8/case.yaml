stage: decode
about: plan.txt with a Latin-1 byte
copy: [tree.npz, kb_m.json, call_all/merge.json, call_all/plan.txt, call_all/path.json, call_all/replay.json]
files:
- path: '{run}/call_all/plan.txt'
  edits:
  - {append_bytes: 3b20e90a}
args: ['{run}/call_all/plan.txt', --scene, '{phone_scene}', --kb-m, '{run}/kb_m.json']
exit: 3
message: ['{run}/call_all/plan.txt', UTF-8]
unchanged: ['{run}']
