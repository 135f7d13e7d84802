stage: show
about: path.json whose steps is a string
copy: [call_all/path.json]
files:
- path: '{run}/call_all/path.json'
  edits:
  - json:
      set:
      - {path: steps, value: x}
args: ['{run}/call_all/path.json']
exit: 3
message: ['{run}/call_all/path.json', path]
unchanged: ['{run}']
