stage: picture partition
about: --drawer bogus
copy: []
files: []
args: ['{case}/partition.json', --drawer, bogus, --out, '{out}']
exit: 2
message:
- --drawer
- "'bogus'"
absent: ['{out}']
unchanged: ['{run}']
