stage: extract
about: --out names an existing regular file
copy: [tree.npz]
files:
- path: '{tmp}/not_a_folder'
  text: "a file\n"
args: ['{run}/tree.npz', --out, '{tmp}/not_a_folder']
exit: 3
message: ['{tmp}/not_a_folder']
unchanged: ['{run}', '{tmp}']
