name: rd16180-006-spatial
description: 'family spatial: random 6-6 platform 6 of scripts/random_designs.py --seed 16180 (attempt 0); base
  radius 153.2, platform 95; leg ranges per leg.'
base:
  B1: [151.573, 37.3628, -0.0]
  B2: [-64.9691, 127.527, 0.0]
  B3: [-119.837, 99.4284, 0.0]
  B4: [-107.199, -99.0502, 0.0]
  B5: [-63.8462, -143.795, 0.0]
  B6: [148.743, -24.8204, 0.0]
platform:
  P1: [68.7515, 71.409, -3.11978]
  P2: [5.13882, 96.2332, -3.97503]
  P3: [-76.1688, 43.3878, 0.429414]
  P4: [-89.311, -17.668, 0.00307723]
  P5: [8.37882, -98.2005, 1.43103]
  P6: [73.3524, -71.4968, -3.67831]
legs:
- {name: l1, base: B1, platform: P1, min: 192.193, max: 294.764}
- {name: l2, base: B2, platform: P2, min: 150.866, max: 349.372}
- {name: l3, base: B3, platform: P3, min: 206.214, max: 377.925}
- {name: l4, base: B4, platform: P4, min: 181.423, max: 277.939}
- {name: l5, base: B5, platform: P5, min: 186.309, max: 350.83}
- {name: l6, base: B6, platform: P6, min: 182.706, max: 399.192}
