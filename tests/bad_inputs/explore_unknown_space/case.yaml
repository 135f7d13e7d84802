stage: explore
about: --space joint (not one of explorers.EXPLORERS)
files: []
args: ['{phone_scene}', --out, '{out}', --space, joint]
exit: 2
message: [--space, "'joint'", "'c'", "'ef'"]
absent: ['{out}']
