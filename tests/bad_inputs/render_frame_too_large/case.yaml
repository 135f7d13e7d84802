stage: render
about: --width 99998, more than OpenGL's framebuffer allows
copy:
- call_all/path.json
files: []
args:
- '{run}/call_all/path.json'
- --scene
- '{phone_scene}'
- --out
- '{out}'
- --width
- 99998
exit: 3
message:
- --width
- 99998 x 480
- larger than OpenGL
absent:
- '{out}'
unchanged:
- '{run}'
