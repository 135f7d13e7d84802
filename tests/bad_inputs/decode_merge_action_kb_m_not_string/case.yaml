stage: decode
about: merge.json maps the first step to a number
copy: [tree.npz, kb_m.json, call_all/merge.json, call_all/plan.txt, call_all/path.json, call_all/replay.json]
files:
- path: '{run}/call_all/merge.json'
  edits:
  - json:
      set:
      - path: [actions, go_free_to_touch_key1__push_key1, kb_m_action]
        value: 7
args: ['{run}/call_all/plan.txt', --scene, '{phone_scene}', --kb-m, '{run}/kb_m.json']
exit: 3
message: ['{run}/call_all/merge.json', go_free_to_touch_key1__push_key1]
unchanged: ['{run}']
