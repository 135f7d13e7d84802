stage: extract
about: an archive of another kind
copy: [tree.npz, kb_m.json, kb_m.pddl]
files:
- path: '{run}/tree.npz'
  edits:
  - npz:
      meta_set: {format: cpmp.explore}
args: ['{run}/tree.npz']
exit: 3
message:
- '{run}/tree.npz'
- cpmp.tree
- "'cpmp.explore'"
unchanged: ['{run}']
