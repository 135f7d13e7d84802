stage: init
about: --ee-link names no link of the robot
args: ['{phone_scene}/scene.xml', --out, '{out}', --ee-link, lnk5]
exit: 3
message: ['{phone_scene}/scene.xml', "--ee-link: no link 'lnk5'", "did you mean 'link5'?"]
absent: ['{out}']
