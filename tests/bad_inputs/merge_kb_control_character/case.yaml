stage: merge
about: a KB with a backspace character in a comment
copy: [kb_m.json]
files:
- path: '{tmp}/kb/phone.yaml'
  from: '{phone_kb}'
  edits:
  - replace:
    - ['# call dials it.', "# call dials it. \b"]
- {path: '{tmp}/kb/phone.tasks.yaml', from: '{phone_tasks}'}
args: ['{run}/kb_m.json', --kb, '{tmp}/kb/phone.yaml', --task, call_all, --out, '{out}']
exit: 3
message: ['{tmp}/kb/phone.yaml', '#x0008']
absent: ['{out}']
