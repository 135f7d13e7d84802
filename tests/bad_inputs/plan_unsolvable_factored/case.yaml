stage: plan
about: the factored planner on the untouched-button task
copy: [kb_m.json]
files:
- path: '{tmp}/kb/phone.yaml'
  from: '{phone_kb}'
  edits:
  - replace:
    - - "  called_c: number C has been called\n"
      - "  called_c: number C has been called\n  alarm: the alarm rang\n"
    - - "axioms:\n"
      - "  - name: ring\n    on: touching(alarm_button)\n    eff: alarm\naxioms:\n"
- path: '{tmp}/kb/phone.tasks.yaml'
  text: |
    ring:
      init: [locked]
      goal: alarm
setup:
- [merge, '{run}/kb_m.json', --kb, '{tmp}/kb/phone.yaml', --task, ring, --out, '{run}/ring']
# --why-budget 1: the why-not relaxation still runs before the error line; what it finds is
# tested in tests/test_whynot.py, and its default 30 s budget would add nothing here but time.
args: ['{run}/ring/domain.pddl', --out, '{out}', --planner, factored, --why-budget, 1]
exit: 4
message:
- "'alarm'"
absent: ['{out}']
unchanged: ['{run}']
