stage: extract
about: kb_m.json passed where tree.npz is expected
copy: [tree.npz, kb_m.json, kb_m.pddl]
files: []
args: ['{run}/kb_m.json', --out, '{out}']
exit: 3
message: ['{run}/kb_m.json', archive]
unchanged: ['{run}']
absent: ['{out}']
