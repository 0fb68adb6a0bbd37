# Mesh density of the tibial contact grid: Table 3 (contact force, moment and maximum
# pressure per condyle at the two load peaks of the gait cycle, 27.6 % and 52.21 %).
# Askari & Andersen, Appl. Sci. 2021, §7.
# Run: knee_sim study params/studies/mesh.yaml --out out/mesh
title: "Mesh density (paper Table 3)"
description: >
  The projected grid spacing h of the tibial nodes on the XZ plane at 0.6, 0.4 and 0.2 mm
  (the paper: 10,374 / 23,200 / 92,568 elements), default friction (model B2). The contact
  moment is reported about the anterior axis X (the ab/adduction moment, whose sign
  differs between the condyles as in the paper) in N·m; give `body_height_m` to the table
  for the paper's %BW × BH.
cycles: {until_steady: 5.0e-5, min: 3, max: 6}   # steady: the femur trajectory changes < 50 µm cycle to cycle
cases:
  - name: "h = 0.6 mm"
    set: {contact.mesh_size: 0.0006}
  - name: "h = 0.4 mm"
    set: {contact.mesh_size: 0.0004}
  - name: "h = 0.2 mm"
    set: {contact.mesh_size: 0.0002}
tables:
  - kind: contact_at_phases
    title: "Mesh density analysis at two peaks of a normal walking gait cycle (paper Table 3)"
    phases: [0.276, 0.5221]
    moment_axis: x
  - kind: wear_methods
    title: "Wear by method on each mesh"
