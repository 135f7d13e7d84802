stage: explore
about: --seed -1
files:
- {path: '{tmp}/phone', from: '{phone_scene}'}
args: ['{phone_scene}', --out, '{out}', --seed, -1, --budget, 200]
exit: 3
message: [--seed, '-1']
absent: ['{out}']
