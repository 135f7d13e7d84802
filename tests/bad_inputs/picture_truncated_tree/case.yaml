stage: picture exploration
about: tree.npz cut in half
copy: [tree.npz]
files:
- path: '{run}/tree.npz'
  edits:
  - {truncate: 0.5}
args: ['{run}/tree.npz', --scene, '{phone_scene}', --out, '{out}']
exit: 3
message: ['{run}/tree.npz', .npz]
absent: ['{out}']
unchanged: ['{run}']
