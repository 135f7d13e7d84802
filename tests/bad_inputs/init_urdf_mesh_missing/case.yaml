stage: init
about: a URDF's collision mesh is not in its package
files:
- path: '{tmp}/arm/urdf/arm.urdf'
  text: |
    <robot name="arm">
      <link name="base"><collision><geometry><box size="0.1 0.1 0.1"/></geometry></collision></link>
      <link name="upper"><collision><geometry><mesh filename="package://arm/meshes/upper.stl"/></geometry></collision></link>
      <joint name="j1" type="revolute"><parent link="base"/><child link="upper"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
    </robot>
args: ['{tmp}/arm/urdf/arm.urdf', --out, '{out}']
exit: 3
message: ['{tmp}/arm/urdf/arm.urdf', "link 'upper'", "collision mesh 'package://arm/meshes/upper.stl' not found"]
absent: ['{out}']
