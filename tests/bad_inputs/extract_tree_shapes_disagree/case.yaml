stage: extract
about: fewer labels than vertices
copy: [tree.npz, kb_m.json, kb_m.pddl]
files:
- path: '{run}/tree.npz'
  edits:
  - npz:
      keep_first: {labels: 10}
args: ['{run}/tree.npz']
exit: 3
message: ['{run}/tree.npz', labels]
unchanged: ['{run}']
