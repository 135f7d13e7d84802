stage: plan
about: call_all on the 2-joint phone, which reaches key1 and lock only
copy: []
files: []
setup:
- [python, '{root}/scenes/phone/generate.py', --joints, 2, --out, '{tmp}/phone2']
- [explore, '{tmp}/phone2', --out, '{run}', --budget, 8000]
- [extract, '{run}/tree.npz']
- [merge, '{run}/kb_m.json', --kb, '{phone_kb}', --task, call_all, --out, '{run}/call_all']
args: ['{run}/call_all/domain.pddl']
exit: 4
message: ['{run}/call_all/problem.pddl', unsolvable]
absent: ['{out}']
unchanged: ['{run}']
