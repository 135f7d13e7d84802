stage: show
about: tree.npz whose meta lacks the joint names
copy: [tree.npz]
files:
- path: '{run}/tree.npz'
  edits:
  - npz:
      meta_delete: [joints]
args: ['{run}/tree.npz']
exit: 3
message: ['{run}/tree.npz', joints]
unchanged: ['{run}']
