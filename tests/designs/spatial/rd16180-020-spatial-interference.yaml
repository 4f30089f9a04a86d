name: rd16180-020-spatial-interference
description: 'family spatial-interference: random 6-6 platform 20 of scripts/random_designs.py --seed 16180 (attempt
  0); base radius 318.4, platform 240.9; leg ranges one ratio; leg diameter 38.79 (least distance 87.45 at the nominal
  pose).'
base:
  B1: [339.021, 8.34094, -0.0]
  B2: [-91.4965, 303.014, 0.0]
  B3: [-196.714, 269.528, -0.0]
  B4: [-250.233, -221.632, -0.0]
  B5: [-151.507, -271.681, -0.0]
  B6: [285.703, -92.3479, -0.0]
platform:
  P1: [175.669, 173.959, -5.34966]
  P2: [94.0683, 208.367, 8.16585]
  P3: [-228.12, 67.2224, -1.01684]
  P4: [-241.037, -19.2413, 1.09193]
  P5: [82.7266, -234.198, -0.843841]
  P6: [153.643, -180.286, 11.0585]
legs:
- {name: l1, base: B1, platform: P1, min: 466.133, max: 815.637}
- {name: l2, base: B2, platform: P2, min: 447.423, max: 782.9}
- {name: l3, base: B3, platform: P3, min: 437.33, max: 765.238}
- {name: l4, base: B4, platform: P4, min: 435.641, max: 762.283}
- {name: l5, base: B5, platform: P5, min: 470.815, max: 823.83}
- {name: l6, base: B6, platform: P6, min: 459.72, max: 804.417}
leg_diameter: 38.7928
