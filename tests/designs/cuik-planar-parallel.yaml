name: cuik-planar-parallel
description: >-
  family cuik: the PlanarParallel example of CuikSuite (Haug's base and platform, l1, l2 in
  [sqrt(2), 2], l3 in [1, 3], no joint limits; exact area 4.1611, three components, the middle
  one two lobes touching at (0, 0) with tangent boundaries).
base: {C: [-1, 0], D: [1, 0], E: [2, 0]}
platform: {A: [-1, 0], B: [1, 0]}
legs:
  - {name: l1, base: C, platform: A, min: sqrt(2), max: 2}
  - {name: l2, base: D, platform: A, min: sqrt(2), max: 2}
  - {name: l3, base: E, platform: B, min: 1, max: 3}
