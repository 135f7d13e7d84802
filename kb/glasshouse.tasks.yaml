# Tasks for kb/glasshouse.yaml; one exploration of scenes/glasshouse serves them all.
water_and_light:
  description: everything starts closed and off; care for the beans
  init: []
  goal: beans_cared
light_only:
  description: turn the light on
  init: []
  goal: light_on
