stage: picture exploration
about: tree.npz whose vertex modes index no mode state
copy: [tree.npz]
files:
- path: '{run}/tree.npz'
  edits:
  - npz:
      add: {modes: 5}
args: ['{run}/tree.npz', --scene, '{phone_scene}', --out, '{out}']
exit: 3
message: ['{run}/tree.npz', modes]
absent: ['{out}']
unchanged: ['{run}']
