stage: picture exploration
about: tree.npz whose meta member lacks the joint names
copy: [tree.npz]
files:
- path: '{run}/tree.npz'
  edits:
  - npz:
      meta_delete: [joints]
args: ['{run}/tree.npz', --scene, '{phone_scene}', --out, '{out}']
exit: 3
message: ['{run}/tree.npz', joints]
absent: ['{out}']
unchanged: ['{run}']
