stage: picture exploration
about: --plane diag for an exploration
copy: [tree.npz]
files: []
args: ['{run}/tree.npz', --scene, '{phone_scene}', --plane, diag, --out, '{out}']
exit: 2
message:
- --plane
- "'diag'"
absent: ['{out}']
unchanged: ['{run}']
