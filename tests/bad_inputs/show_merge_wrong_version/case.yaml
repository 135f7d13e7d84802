stage: show
about: a merge.json of format version 9
copy: [call_all/merge.json]
files:
- path: '{run}/call_all/merge.json'
  edits:
  - json:
      set:
      - {path: version, value: 9}
args: ['{run}/call_all/merge.json']
exit: 3
message: ['{run}/call_all/merge.json', version 9]
unchanged: ['{run}']
