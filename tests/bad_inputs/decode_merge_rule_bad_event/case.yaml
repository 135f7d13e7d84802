stage: decode
about: "a rule in merge.json's kb with a malformed event"
copy: [tree.npz, kb_m.json, call_all/merge.json, call_all/plan.txt, call_all/path.json, call_all/replay.json]
files:
- path: '{run}/call_all/merge.json'
  edits:
  - json:
      set:
      - {path: kb.rules.0.on, value: touching key1}
args: ['{run}/call_all/plan.txt', --scene, '{phone_scene}', --kb-m, '{run}/kb_m.json']
exit: 3
message: ['{run}/call_all/merge.json', 'kb.rules[0].on']
unchanged: ['{run}']
