stage: merge
about: a merge.json passed as kb_m.json
copy: [kb_m.json, call_all/merge.json]
files:
- {path: '{tmp}/kb/phone.yaml', from: '{phone_kb}'}
- {path: '{tmp}/kb/phone.tasks.yaml', from: '{phone_tasks}'}
args: ['{run}/call_all/merge.json', --kb, '{tmp}/kb/phone.yaml', --task, call_all, --out, '{out}']
exit: 3
message:
- '{run}/call_all/merge.json'
- cpmp.kb_m
- "'cpmp.merge'"
absent: ['{out}']
