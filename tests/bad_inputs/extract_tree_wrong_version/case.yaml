stage: extract
about: a tree of format version 2
copy: [tree.npz, kb_m.json, kb_m.pddl]
files:
- path: '{run}/tree.npz'
  edits:
  - npz:
      meta_set: {version: 2}
args: ['{run}/tree.npz']
exit: 3
message: ['{run}/tree.npz', format version 2]
unchanged: ['{run}']
