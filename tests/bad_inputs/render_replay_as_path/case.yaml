stage: render
about: replay.json given where path.json belongs
copy: [call_all/replay.json]
files: []
args: ['{run}/call_all/replay.json', --scene, '{phone_scene}', --out, '{out}']
exit: 3
message:
- '{run}/call_all/replay.json'
- cpmp.path
- "'cpmp.replay'"
absent: ['{out}']
unchanged: ['{run}']
