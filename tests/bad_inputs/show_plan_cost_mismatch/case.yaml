stage: show
about: plan.txt missing its last step
copy: [call_all/plan.txt]
files:
- path: '{run}/call_all/plan.txt'
  edits:
  - delete_lines: [-3]  # the last step: the cost line and the provenance comment follow it
args: ['{run}/call_all/plan.txt']
exit: 3
message: ['{run}/call_all/plan.txt', 'says {plan_steps}', 'has {plan_steps_less_1}']
unchanged: ['{run}']
