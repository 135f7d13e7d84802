stage: extract
about: vertex modes index no mode state
copy: [tree.npz, kb_m.json, kb_m.pddl]
files:
- path: '{run}/tree.npz'
  edits:
  - npz:
      add: {modes: 5}
args: ['{run}/tree.npz']
exit: 3
message: ['{run}/tree.npz', modes]
unchanged: ['{run}']
