stage: render
about: path.json whose steps is a string
copy: [call_all/path.json]
files:
- path: '{run}/call_all/path.json'
  edits:
  - json:
      set:
      - {path: steps, value: all of them}
args: ['{run}/call_all/path.json', --scene, '{phone_scene}', --out, '{out}']
exit: 3
message:
- '{run}/call_all/path.json'
- "'steps'"
absent: ['{out}']
unchanged: ['{run}']
