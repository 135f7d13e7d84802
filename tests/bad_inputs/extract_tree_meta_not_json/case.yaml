stage: extract
about: the meta member is not JSON
copy: [tree.npz, kb_m.json, kb_m.pddl]
files:
- path: '{run}/tree.npz'
  edits:
  - npz: {meta_text: '{not json'}
args: ['{run}/tree.npz']
exit: 3
message:
- '{run}/tree.npz'
- "'meta'"
- JSON
unchanged: ['{run}']
