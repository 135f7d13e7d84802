stage: extract
about: the labels array is gone
copy: [tree.npz, kb_m.json, kb_m.pddl]
files:
- path: '{run}/tree.npz'
  edits:
  - npz:
      drop: [labels]
args: ['{run}/tree.npz']
exit: 3
message:
- '{run}/tree.npz'
- "missing arrays ['labels']"
unchanged: ['{run}']
