# KB_O of the paper's glasshouse (Choi & Amir, Figures 1, 2 and 6): beans need
# water and light. Knowledge of the objects only, valid for any robot: which
# button does what, and what must never happen. The doors' states are the
# scene's (the robot opens and closes them); the KB names them to state the
# invariant.
name: glasshouse
description: a bean room with a light and a small room with a shower, joined to the main room by doors
propositions:
  light_on: the light over the beans is on
  shower_on: the shower over the beans is running
  door1_open: door1, between the main room and the bean room, is open
  door2_open: door2, between the bean room and the small room, is open
  door3_open: door3, between the main room and the small room, is open
rules:
  # Pushing a button toggles its device.
  - name: light_switch_on
    on: touching(light_button)
    pre: not light_on
    eff: light_on
  - name: light_switch_off
    on: touching(light_button)
    pre: light_on
    eff: not light_on
  - name: shower_switch_on
    on: touching(shower_button)
    pre: not shower_on
    eff: shower_on
  - name: shower_switch_off
    on: touching(shower_button)
    pre: shower_on
    eff: not shower_on
axioms:
  invariants:
    # At any time the shower is off or door3 is closed (water must not reach the main room).
    - not shower_on or not door3_open
  derived:
    beans_cared: light_on and shower_on
