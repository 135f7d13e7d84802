stage: explore
about: --workers far above the machine's cores
files: []
args:
- '{phone_scene}'
- --out
- '{out}'
- --workers
- 10000
exit: 3
message:
- --workers
- at most
- per core
- '10000'
absent:
- '{out}'
