name: small-platform
description: >-
  A small platform (joints 0.25 from P) on wide legs, so that the dextrous workspace is not
  empty: with leg-length limits only, it is the intersection of the annuli
  min_i + 0.25 <= |P - base_i| <= max_i - 0.25.
base:     {D: [0, 0], E: [4, 0], F: [2, 3.4]}
platform: {A: [-sqrt(3)/8, -1/8], B: [sqrt(3)/8, -1/8], C: [0, 1/4]}
legs:
  - {name: l1, base: D, platform: A, min: 1, max: 3.5}
  - {name: l2, base: E, platform: B, min: 1, max: 3.5}
  - {name: l3, base: F, platform: C, min: 1, max: 3.5}
