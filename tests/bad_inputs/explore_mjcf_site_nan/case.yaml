stage: explore
about: a zone's site at x = nan (MuJoCo only warns)
files:
- path: '{tmp}/phone'
  from: '{phone_scene}'
- path: '{tmp}/phone/scene.xml'
  edits:
  - replace:
    - - <site name="key1_zone" type="sphere" pos="0.500 0.3 0.75"
      - <site name="key1_zone" type="sphere" pos="nan 0.3 0.75"
args:
- '{tmp}/phone'
- --out
- '{out}'
- --budget
- 200
exit: 3
message:
- '{tmp}/phone/scene.xml'
- site 'key1_zone'
- pos
- finite
absent:
- '{out}'
