# KB_O of the UR5 workcell (scenes/ur5): a lamp and a fan switched by two buttons on a wall,
# and a drawer of papers the robot opens and closes. Valid for any robot: what the buttons do
# and what must never happen. The drawer's state is the scene's; the KB names it for the invariant.
name: ur5
description: a wall with a lamp button and a fan button, and a drawer of papers beside it
propositions:
  lamp_on: the desk lamp is on
  fan_on: the fan is blowing
  drawer_open: the drawer of papers is open
rules:
  - name: lamp_switch_on
    on: touching(lamp)
    pre: not lamp_on
    eff: lamp_on
  - name: lamp_switch_off
    on: touching(lamp)
    pre: lamp_on
    eff: not lamp_on
  - name: fan_switch_on
    on: touching(fan)
    pre: not fan_on
    eff: fan_on
  - name: fan_switch_off
    on: touching(fan)
    pre: fan_on
    eff: not fan_on
axioms:
  invariants:
    # The fan must never blow while the drawer is open: the papers would fly.
    - not fan_on or not drawer_open
  derived:
    reading_light: lamp_on and drawer_open
