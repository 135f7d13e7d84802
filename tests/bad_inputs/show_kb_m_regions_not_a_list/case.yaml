stage: show
about: kb_m.json whose regions is a number
copy: [kb_m.json]
files:
- path: '{run}/kb_m.json'
  edits:
  - json:
      set:
      - {path: regions, value: 5}
args: ['{run}/kb_m.json']
exit: 3
message: ['{run}/kb_m.json', kb_m]
unchanged: ['{run}']
