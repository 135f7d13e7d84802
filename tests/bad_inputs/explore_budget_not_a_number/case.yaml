stage: explore
about: --budget many
files:
- {path: '{tmp}/phone', from: '{phone_scene}'}
args: ['{phone_scene}', --out, '{out}', --budget, many]
exit: 2
message: [--budget, integer]
absent: ['{out}']
