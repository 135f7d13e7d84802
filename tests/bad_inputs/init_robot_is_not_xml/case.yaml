stage: init
about: the robot file is plain text
files:
- path: '{tmp}/robot.urdf'
  text: "this is not a URDF\n"
args: ['{tmp}/robot.urdf', --out, '{out}']
exit: 3
message: ['{tmp}/robot.urdf', not valid XML, expected a URDF or an MJCF]
absent: ['{out}']
