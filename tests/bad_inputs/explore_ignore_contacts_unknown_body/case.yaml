stage: explore
about: an ignored contact pair names a body the MJCF does not have
files:
- {path: '{tmp}/phone', from: '{phone_scene}'}
- path: '{tmp}/phone/scene.yaml'
  edits:
  - append: "ignore_contacts:\n  - [link2, lnk4]\n"
args: ['{tmp}/phone', --out, '{out}', --budget, 200]
exit: 3
message: ['{tmp}/phone/scene.yaml', "ignore_contacts[0]: no body 'lnk4' in the MJCF", "did you mean 'link4'?"]
absent: ['{out}']
