stage: decode
about: the glasshouse scene given for a phone run
copy: [tree.npz, kb_m.json, call_all/merge.json, call_all/plan.txt, call_all/path.json, call_all/replay.json]
files: []
args: ['{run}/call_all/plan.txt', --scene, '{glasshouse_scene}', --kb-m, '{run}/kb_m.json']
exit: 3
message: ['{glasshouse_scene}/scene.yaml', '{run}/tree.npz', differ]
unchanged: ['{run}']
