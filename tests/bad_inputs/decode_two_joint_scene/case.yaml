stage: decode
about: the 2-joint phone variant given for a 5-joint run
copy: [tree.npz, kb_m.json, call_all/merge.json, call_all/plan.txt, call_all/path.json, call_all/replay.json]
files: []
setup:
- [python, '{root}/scenes/phone/generate.py', --joints, 2, --out, '{tmp}/phone2']
args: ['{run}/call_all/plan.txt', --scene, '{tmp}/phone2', --kb-m, '{run}/kb_m.json']
exit: 3
message: ['{tmp}/phone2/scene.yaml', joints]
unchanged: ['{run}']
