stage: decode
about: --tree names kb_m.json
copy: [tree.npz, kb_m.json, call_all/merge.json, call_all/plan.txt, call_all/path.json, call_all/replay.json]
files: []
args: ['{run}/call_all/plan.txt', --scene, '{phone_scene}', --kb-m, '{run}/kb_m.json', --tree, '{run}/kb_m.json']
exit: 3
message: ['{run}/kb_m.json', .npz]
unchanged: ['{run}']
