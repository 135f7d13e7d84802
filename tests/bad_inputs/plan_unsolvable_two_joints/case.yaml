stage: plan
about: call_all on the 2-joint phone, which reaches key1 and lock only
# conftest's two_joint_phone: scenes/phone/generate.py --joints 2, explored with 3000 states and
# extracted once per session (tests/test_explore.py and tests/test_whynot.py read it too)
copy: []
files:
- path: '{run}/kb_m.json'
  from: '{two_joint_run}/kb_m.json'
- path: '{run}/explore.json'
  from: '{two_joint_run}/explore.json'
setup:
- [merge, '{run}/kb_m.json', --kb, '{phone_kb}', --task, call_all, --out, '{run}/call_all']
args: ['{run}/call_all/domain.pddl']
exit: 4
message: ['{run}/call_all/problem.pddl', unsolvable]
absent: ['{out}']
unchanged: ['{run}']
