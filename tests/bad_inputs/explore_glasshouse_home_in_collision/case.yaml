stage: explore
about: "the arm's home goes through a wall"
files:
- {path: '{tmp}/glasshouse', from: '{glasshouse_scene}'}
- path: '{tmp}/glasshouse/scene.yaml'
  edits:
  - replace:
    - ['home: [0.0, 0.0, 0.0, 0.0]', 'home: [0.0, 2.5, 0.0, 0.0]']
args: ['{tmp}/glasshouse', --out, '{out}', --budget, 200]
exit: 3
message: ['{tmp}/glasshouse/scene.yaml', robot.home is in collision, link4_g-wall_east_1]
absent: ['{out}']
