stage: picture partition
about: tree.npz given where partition.json belongs
copy: [tree.npz]
files: []
args: ['{run}/tree.npz', --out, '{out}/x.png']
exit: 3
message: ['{run}/tree.npz', not valid JSON]
absent: ['{out}']
unchanged: ['{run}']
