stage: merge
about: an empty tasks file
copy: [kb_m.json]
files:
- {path: '{tmp}/kb/phone.yaml', from: '{phone_kb}'}
- {path: '{tmp}/kb/phone.tasks.yaml', text: ''}
args: ['{run}/kb_m.json', --kb, '{tmp}/kb/phone.yaml', --task, call_all, --out, '{out}']
exit: 3
message: ['{tmp}/kb/phone.tasks.yaml', found nothing]
absent: ['{out}']
