stage: decode
about: a merge.json of format version 2
copy: [tree.npz, kb_m.json, call_all/merge.json, call_all/plan.txt, call_all/path.json, call_all/replay.json]
files:
- path: '{run}/call_all/merge.json'
  edits:
  - json:
      set:
      - {path: version, value: 2}
args: ['{run}/call_all/plan.txt', --scene, '{phone_scene}', --kb-m, '{run}/kb_m.json']
exit: 3
message: ['{run}/call_all/merge.json', version 2]
unchanged: ['{run}']
