stage: explore
about: --range nan (the check on --step blamed --step)
files: []
args:
- '{phone_scene}'
- --out
- '{out}'
- --range
- nan
exit: 3
message:
- --range
- nan
- finite
absent:
- '{out}'
