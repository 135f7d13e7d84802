stage: decode
about: 'step 1 twice: the second starts in free while the robot touches key1'
copy: [tree.npz, kb_m.json, call_all/merge.json, call_all/plan.txt, call_all/path.json, call_all/replay.json]
files:
- path: '{run}/call_all/plan.txt'
  edits:
  - replace_lines: {2: (go_free_to_touch_key1__push_key1)}
args: ['{run}/call_all/plan.txt', --scene, '{phone_scene}', --kb-m, '{run}/kb_m.json']
exit: 3
message:
- '{run}/call_all/plan.txt'
- step 2
- "'go_free_to_touch_key1__push_key1'"
- free
- touch_key1
unchanged: ['{run}']
