stage: render
about: --fps 0
copy: [call_all/path.json]
files: []
args: ['{run}/call_all/path.json', --scene, '{phone_scene}', --out, '{out}', --fps, 0]
exit: 2
message: [--fps]
absent: ['{out}']
unchanged: ['{run}']
