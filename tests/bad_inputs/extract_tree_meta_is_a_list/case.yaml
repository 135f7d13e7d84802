stage: extract
about: the meta member is a JSON list
copy: [tree.npz, kb_m.json, kb_m.pddl]
files:
- path: '{run}/tree.npz'
  edits:
  - npz: {meta_text: '[1, 2, 3]'}
args: ['{run}/tree.npz']
exit: 3
message: ['{run}/tree.npz', meta]
unchanged: ['{run}']
