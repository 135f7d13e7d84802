stage: extract
about: the meta member lacks the joint names
copy: [tree.npz, kb_m.json, kb_m.pddl]
files:
- path: '{run}/tree.npz'
  edits:
  - npz:
      meta_delete: [joints]
args: ['{run}/tree.npz']
exit: 3
message: ['{run}/tree.npz', joints]
unchanged: ['{run}']
