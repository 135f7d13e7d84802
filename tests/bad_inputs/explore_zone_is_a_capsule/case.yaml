stage: explore
about: a zone site that is neither a sphere nor a box
files:
- {path: '{tmp}/phone', from: '{phone_scene}'}
- path: '{tmp}/phone/scene.xml'
  edits:
  - replace:
    - [<site name="b_zone" type="sphere", <site name="b_zone" type="capsule"]
args: ['{tmp}/phone', --out, '{out}', --budget, 200]
exit: 3
message:
- '{tmp}/phone/scene.yaml'
- objects.b.zone
- "'b_zone'"
- sphere or a box
absent: ['{out}']
