name: rd14142-011-spatial-interference
description: 'family spatial-interference: random 6-6 platform 11 of scripts/random_designs.py --seed 14142 (attempt
  0); base radius 342, platform 122.2; leg ranges one ratio; leg diameter 29 (least distance 85.42 at the nominal
  pose).'
base:
  B1: [339.387, 122.434, -0.0]
  B2: [-130.282, 341.84, 0.0]
  B3: [-245.195, 224.543, -0.0]
  B4: [-256.292, -209.352, 0.0]
  B5: [-145.181, -324.531, 0.0]
  B6: [314.542, -37.6053, -0.0]
platform:
  P1: [90.5625, 74.3459, 4.88821]
  P2: [15.8392, 115.474, 0.183258]
  P3: [-112.328, 26.8834, -3.12929]
  P4: [-107.786, -60.6018, 5.55142]
  P5: [18.5916, -122.431, -4.82868]
  P6: [102.104, -81.3907, 3.54171]
legs:
- {name: l1, base: B1, platform: P1, min: 332.322, max: 775.055}
- {name: l2, base: B2, platform: P2, min: 317.093, max: 739.538}
- {name: l3, base: B3, platform: P3, min: 298.943, max: 697.207}
- {name: l4, base: B4, platform: P4, min: 300.588, max: 701.044}
- {name: l5, base: B5, platform: P5, min: 309.641, max: 722.159}
- {name: l6, base: B6, platform: P6, min: 326.625, max: 761.769}
leg_diameter: 29.0049
