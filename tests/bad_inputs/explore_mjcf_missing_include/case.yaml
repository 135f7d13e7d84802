stage: explore
about: the MJCF includes a file that does not exist
files:
- {path: '{tmp}/phone', from: '{phone_scene}'}
- path: '{tmp}/phone/scene.xml'
  edits:
  - replace:
    - - "  <worldbody>\n"
      - "  <include file=\"parts/missing.xml\"/>\n  <worldbody>\n"
args: ['{tmp}/phone', --out, '{out}', --budget, 200]
exit: 3
message: ['{tmp}/phone/scene.xml', MuJoCo rejected the model, missing.xml]
absent: ['{out}']
