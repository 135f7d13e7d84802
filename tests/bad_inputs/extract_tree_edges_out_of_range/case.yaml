stage: extract
about: edges name vertices that do not exist
copy: [tree.npz, kb_m.json, kb_m.pddl]
files:
- path: '{run}/tree.npz'
  edits:
  - npz:
      add: {edges: 10000000}
args: ['{run}/tree.npz']
exit: 3
message:
- '{run}/tree.npz'
- "'edges'"
unchanged: ['{run}']
