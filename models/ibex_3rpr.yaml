name: ibex-3rpr
description: >-
  The 3-RPR of IBEX's continuation examples (plugins/continuation/examples/3RPR.cpp): base
  joints (sqrt(3)/2, -1/2), (0, 1), (-sqrt(3)/2, -1/2); platform joints 0.5 (cos, sin) at 30,
  150 and 270 deg; legs in [0.5, 1.5].  With the rows in this order det [e_i^T, (R p_i) x e_i]
  = -(3 sqrt(3)/4) sin(phi + 60deg) (x^2 + y^2 - 5/4 + cos(phi + 60deg)): at constant phi the
  singular curve is the circle of radius sqrt(5/4 - cos(phi + 60deg)) about the origin.  The
  singularity constraint |kappa| >= 0.2 keeps both aspects and removes the band about it.
base:
  C1: [sqrt(3)/2, -1/2]
  C2: [0, 1]
  C3: [-sqrt(3)/2, -1/2]
platform:
  A1: [0.5*sqrt(3)/2, 0.5/2]
  A2: [-0.5*sqrt(3)/2, 0.5/2]
  A3: [0, -0.5]
legs:
  - {name: l1, base: C1, platform: A1, min: 0.5, max: 1.5}
  - {name: l2, base: C2, platform: A2, min: 0.5, max: 1.5}
  - {name: l3, base: C3, platform: A3, min: 0.5, max: 1.5}
singularity: {min: 0.2}
