stage: explore
about: --step larger than --range
files:
- {path: '{tmp}/phone', from: '{phone_scene}'}
args: ['{phone_scene}', --out, '{out}', --step, 0.5, --range, 0.3]
exit: 3
message: [--step, '0.5']
absent: ['{out}']
