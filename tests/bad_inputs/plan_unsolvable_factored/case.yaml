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
args: ['{run}/ring/domain.pddl', --out, '{out}', --planner, factored]
exit: 4
message:
- "'alarm'"
absent: ['{out}']
unchanged: ['{run}']
