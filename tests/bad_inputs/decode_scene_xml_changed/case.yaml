stage: decode
about: scene.xml edited after exploration (the wall moved 5 cm)
copy: [tree.npz, kb_m.json, call_all/merge.json, call_all/plan.txt, call_all/path.json, call_all/replay.json]
files:
- {path: '{tmp}/phone', from: '{phone_scene}'}
- path: '{tmp}/phone/scene.xml'
  edits:
  - replace:
    - [pos="0.600 0 0.6", pos="0.550 0 0.6"]
args: ['{run}/call_all/plan.txt', --scene, '{tmp}/phone', --kb-m, '{run}/kb_m.json']
exit: 3
message: ['{run}/tree.npz', scene.xml]
unchanged: ['{run}']
