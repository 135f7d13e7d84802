stage: render
about: --lookat with two coordinates
copy: [call_all/path.json]
files: []
args: ['{run}/call_all/path.json', --scene, '{phone_scene}', --out, '{out}', --lookat, '1,2']
exit: 2
message:
- --lookat
- "'1,2'"
absent: ['{out}']
unchanged: ['{run}']
