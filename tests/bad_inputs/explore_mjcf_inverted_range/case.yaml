stage: explore
about: "a joint range upside down (MuJoCo's autolimits then drops the limit)"
files:
- {path: '{tmp}/phone', from: '{phone_scene}'}
- path: '{tmp}/phone/scene.xml'
  edits:
  - replace:
    - [<joint name="j3" type="hinge" axis="0 1 0" range="-2.2 2.2"/>, <joint name="j3" type="hinge" axis="0 1 0" range="2.2 -2.2"/>]
args: ['{tmp}/phone', --out, '{out}', --budget, 200]
exit: 3
message:
- '{tmp}/phone/scene.xml'
- "'j3'"
- range
absent: ['{out}']
