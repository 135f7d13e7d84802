stage: explore
about: a limited joint whose range is upside down
files:
- {path: '{tmp}/phone', from: '{phone_scene}'}
- path: '{tmp}/phone/scene.xml'
  edits:
  - replace:
    - [<joint name="j3" type="hinge" axis="0 1 0" range="-2.2 2.2"/>, <joint name="j3" type="hinge" axis="0 1 0" range="2.2 -2.2" limited="true"/>]
args: ['{tmp}/phone', --out, '{out}', --budget, 200]
exit: 3
message:
- '{tmp}/phone/scene.xml'
- MuJoCo rejected the model
- range[0]
- "'j3'"
absent: ['{out}']
