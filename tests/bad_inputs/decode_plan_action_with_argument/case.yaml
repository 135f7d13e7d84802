stage: decode
about: "a plan step with an argument merge.json's action lacks"
copy: [tree.npz, kb_m.json, call_all/merge.json, call_all/plan.txt, call_all/path.json, call_all/replay.json]
files:
- path: '{run}/call_all/plan.txt'
  edits:
  - replace_lines: {4: (go_touch_key2_to_free now)}
args: ['{run}/call_all/plan.txt', --scene, '{phone_scene}', --kb-m, '{run}/kb_m.json']
exit: 3
message:
- '{run}/call_all/plan.txt'
- step 4
- "'go_touch_key2_to_free now'"
unchanged: ['{run}']
