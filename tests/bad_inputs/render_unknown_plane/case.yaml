stage: render
about: --plane diag
copy: [call_all/path.json]
files: []
args: ['{run}/call_all/path.json', --scene, '{phone_scene}', --out, '{out}', --plane, diag]
exit: 2
message:
- --plane
- "'diag'"
absent: ['{out}']
unchanged: ['{run}']
