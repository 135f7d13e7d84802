stage: explore
about: --budget 1
files:
- {path: '{tmp}/phone', from: '{phone_scene}'}
args: ['{phone_scene}', --out, '{out}', --budget, 1]
exit: 3
message: [--budget, at least 2]
absent: ['{out}']
