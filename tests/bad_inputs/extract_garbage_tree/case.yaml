stage: extract
about: tree.npz holds text
copy: [tree.npz, kb_m.json, kb_m.pddl]
files:
- path: '{run}/tree.npz'
  text: "hello, I am not an archive\n"
args: ['{run}/tree.npz']
exit: 3
message: ['{run}/tree.npz', not a readable .npz archive]
unchanged: ['{run}']
