stage: render
about: a path.json of format version 2
copy: [call_all/path.json]
files:
- path: '{run}/call_all/path.json'
  edits:
  - json:
      set:
      - {path: version, value: 2}
args: ['{run}/call_all/path.json', --scene, '{phone_scene}', --out, '{out}']
exit: 3
message: ['{run}/call_all/path.json', version 2]
absent: ['{out}']
unchanged: ['{run}']
