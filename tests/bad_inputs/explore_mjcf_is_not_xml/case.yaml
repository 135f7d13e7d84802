stage: explore
about: scene.xml is plain text
files:
- {path: '{tmp}/phone', from: '{phone_scene}'}
- path: '{tmp}/phone/scene.xml'
  text: "this is not MJCF\n"
args: ['{tmp}/phone', --out, '{out}', --budget, 200]
exit: 3
message: ['{tmp}/phone/scene.xml', MuJoCo rejected the model]
absent: ['{out}']
