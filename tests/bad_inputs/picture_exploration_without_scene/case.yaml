stage: picture exploration
about: the exploration drawn without the scene it was explored in
copy: [tree.npz]
files: []
args: ['{run}/tree.npz', --out, '{out}/x.png']
exit: 2
message: [Missing option, --scene]
absent: ['{out}']
unchanged: ['{run}']
