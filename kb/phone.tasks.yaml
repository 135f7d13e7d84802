# Tasks over kb/phone.yaml: `init` lists the propositions true at the start.
call_all:
  description: call numbers A, B and C (the paper's Sec. 7 goal)
  init: [locked]
  goal: called_a and called_b and called_c
call_b:
  description: call number B
  init: [locked]
  goal: called_b
unlock_only:
  description: unlock the keypad and leave it unlocked
  init: [locked]
  goal: unlocked
call_all_derived:
  description: the call_all goal through the derived proposition all_called
  init: [locked]
  goal: all_called
