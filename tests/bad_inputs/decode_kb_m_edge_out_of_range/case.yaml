stage: decode
about: "a KB_M action's edge id beyond the tree's edges, merge.json's hash updated to match"
copy: [tree.npz, kb_m.json, call_all/merge.json, call_all/plan.txt, call_all/path.json, call_all/replay.json]
files:
- path: '{run}/kb_m.json'
  edits:
  - json:
      set:
      - path: actions.0.edges
        value:
        - [99999999, true]
- path: '{run}/call_all/merge.json'
  edits:
  - json:
      set:
      - path: [inputs, kb_m.json]
        sha256_of: '{run}/kb_m.json'
args: ['{run}/call_all/plan.txt', --scene, '{phone_scene}', --kb-m, '{run}/kb_m.json']
exit: 3
message: ['{run}/kb_m.json', '99999999']
unchanged: ['{run}']
