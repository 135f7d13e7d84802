stage: picture exploration
about: --path names a file that is not JSON
copy: [tree.npz]
files:
- path: '{tmp}/path.json'
  text: "steps: 3\n"
args: ['{run}/tree.npz', --scene, '{phone_scene}', --path, '{tmp}/path.json', --out, '{out}']
exit: 3
message: ['{tmp}/path.json', not valid JSON]
absent: ['{out}']
unchanged: ['{run}']
