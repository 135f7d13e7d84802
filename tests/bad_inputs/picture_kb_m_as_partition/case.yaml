stage: picture partition
about: kb_m.json given where partition.json belongs
copy: [kb_m.json]
files: []
args: ['{run}/kb_m.json', --out, '{out}']
exit: 3
message:
- '{run}/kb_m.json'
- cpmp.partition
- "'cpmp.kb_m'"
absent: ['{out}']
unchanged: ['{run}']
