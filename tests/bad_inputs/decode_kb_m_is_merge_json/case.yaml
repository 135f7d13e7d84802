stage: decode
about: --kb-m names merge.json
copy: [tree.npz, kb_m.json, call_all/merge.json, call_all/plan.txt, call_all/path.json, call_all/replay.json]
files: []
args: ['{run}/call_all/plan.txt', --scene, '{phone_scene}', --kb-m, '{run}/call_all/merge.json', --tree, '{run}/tree.npz']
exit: 3
message:
- '{run}/call_all/merge.json'
- cpmp.kb_m
- "'cpmp.merge'"
unchanged: ['{run}']
