stage: extract
about: "an npz archive without cpmp's meta member"
copy: [tree.npz, kb_m.json, kb_m.pddl]
files:
- path: '{run}/tree.npz'
  edits:
  - npz:
      drop: [meta]
args: ['{run}/tree.npz']
exit: 3
message:
- '{run}/tree.npz'
- "'meta'"
unchanged: ['{run}']
