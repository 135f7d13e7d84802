stage: decode
about: tree.npz holds text
copy: [tree.npz, kb_m.json, call_all/merge.json, call_all/plan.txt, call_all/path.json, call_all/replay.json]
files:
- path: '{run}/tree.npz'
  edits:
  - {truncate: 0}
  - {append: PK garbage}
args: ['{run}/call_all/plan.txt', --scene, '{phone_scene}', --kb-m, '{run}/kb_m.json']
exit: 3
message: ['{run}/tree.npz', .npz]
unchanged: ['{run}']
