# KB_O of the paper's keypad experiment (Choi & Amir, Sec. 7): 8 buttons on a wall.
#
# key1, key2, unlock and lock guard the keypad; a, b and c select a number and
# call dials it. Every rule fires when the end-effector starts touching a button.
#
# Reading implemented: the paper says that after a call "the buttons are
# automatically unlocked", but then pushing unlock would serve no purpose after
# the first call. We read it as the keypad locking itself again after each call
# (and clearing the selection), so every call needs key1, key2 and unlock anew.
name: phone
description: a wall keypad that must be unlocked with two keys before each call
propositions:
  locked: the keypad refuses numbers and calls
  key1_pushed: key1 was pushed since the keypad last locked
  key2_pushed: key2 was pushed since the keypad last locked
  selected_a: number A is selected for the next call
  selected_b: number B is selected for the next call
  selected_c: number C is selected for the next call
  called_a: number A has been called
  called_b: number B has been called
  called_c: number C has been called
rules:
  - name: push_key1
    on: touching(key1)
    pre: locked
    eff: key1_pushed
  - name: push_key2
    on: touching(key2)
    pre: locked
    eff: key2_pushed
  - name: push_unlock
    on: touching(unlock)
    pre: locked and key1_pushed and key2_pushed
    eff: [not locked, not key1_pushed, not key2_pushed]
  - name: push_lock
    on: touching(lock)
    pre: not locked
    eff: [locked, not selected_a, not selected_b, not selected_c]
  - name: select_a
    on: touching(a)
    pre: not locked
    eff: [selected_a, not selected_b, not selected_c]
  - name: select_b
    on: touching(b)
    pre: not locked
    eff: [selected_b, not selected_a, not selected_c]
  - name: select_c
    on: touching(c)
    pre: not locked
    eff: [selected_c, not selected_a, not selected_b]
  - name: call_a
    on: touching(call)
    pre: not locked and selected_a
    eff: [called_a, locked, not selected_a]
  - name: call_b
    on: touching(call)
    pre: not locked and selected_b
    eff: [called_b, locked, not selected_b]
  - name: call_c
    on: touching(call)
    pre: not locked and selected_c
    eff: [called_c, locked, not selected_c]
axioms:
  invariants:
    # Only one number is selected at a time ...
    - not selected_a or not selected_b
    - not selected_a or not selected_c
    - not selected_b or not selected_c
    # ... and only while the keypad is unlocked; key flags only count while locked.
    - not locked or not (selected_a or selected_b or selected_c)
    - locked or not (key1_pushed or key2_pushed)
  derived:
    unlocked: not locked
    all_called: called_a and called_b and called_c
