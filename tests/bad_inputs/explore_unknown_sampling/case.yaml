stage: explore
about: --sampling greedy (not one of explorers.SAMPLINGS)
files: []
args: ['{phone_scene}', --out, '{out}', --sampling, greedy]
exit: 2
message: [--sampling, "'greedy'", "'uniform'", "'adaptive'"]
absent: ['{out}']
