stage: render
about: "a step's mode index beyond mode_states"
copy: [call_all/path.json]
files:
- path: '{run}/call_all/path.json'
  edits:
  - json:
      set:
      - {path: steps.0.modes.0, value: 7}
args: ['{run}/call_all/path.json', --scene, '{phone_scene}', --out, '{out}']
exit: 3
message: ['{run}/call_all/path.json', 'steps[0].modes']
absent: ['{out}']
unchanged: ['{run}']
