stage: decode
about: "merge.json's actions recorded as a list of names"
copy: [tree.npz, kb_m.json, call_all/merge.json, call_all/plan.txt, call_all/path.json, call_all/replay.json]
files:
- path: '{run}/call_all/merge.json'
  edits:
  - json:
      set:
      - path: actions
        value: [go_free_to_touch_key1__push_key1]
args: ['{run}/call_all/plan.txt', --scene, '{phone_scene}', --kb-m, '{run}/kb_m.json']
exit: 3
message: ['{run}/call_all/merge.json', actions]
unchanged: ['{run}']
