stage: show
about: explore.json cut in half
copy: [explore.json]
files:
- path: '{run}/explore.json'
  edits:
  - {truncate: 0.5}
args: ['{run}/explore.json']
exit: 3
message: ['{run}/explore.json', not valid JSON]
unchanged: ['{run}']
