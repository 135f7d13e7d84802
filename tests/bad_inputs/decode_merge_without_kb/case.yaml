stage: decode
about: merge.json without its kb section
copy: [tree.npz, kb_m.json, call_all/merge.json, call_all/plan.txt, call_all/path.json, call_all/replay.json]
files:
- path: '{run}/call_all/merge.json'
  edits:
  - json:
      delete: [kb]
args: ['{run}/call_all/plan.txt', --scene, '{phone_scene}', --kb-m, '{run}/kb_m.json']
exit: 3
message: ['{run}/call_all/merge.json', kb]
unchanged: ['{run}']
