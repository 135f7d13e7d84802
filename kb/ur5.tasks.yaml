# Tasks for kb/ur5.yaml; one exploration of scenes/ur5 serves them all.
read_papers:
  description: the fan is on; light the lamp and open the drawer (the fan must go off first)
  init: [fan_on]
  goal: reading_light
lamp_only:
  description: turn the lamp on
  init: []
  goal: lamp_on
