stage: explore
about: a robot joint limited to -inf inf
files:
- path: '{tmp}/phone'
  from: '{phone_scene}'
- path: '{tmp}/phone/scene.xml'
  edits:
  - replace:
    - - <joint name="j3" type="hinge" axis="0 1 0" range="-2.2 2.2"/>
      - <joint name="j3" type="hinge" axis="0 1 0" range="-inf inf"/>
args:
- '{tmp}/phone'
- --out
- '{out}'
- --budget
- 200
exit: 3
message:
- '{tmp}/phone/scene.xml'
- joint 'j3'
- '[-inf, inf]'
- finite
absent:
- '{out}'
