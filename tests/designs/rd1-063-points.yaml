name: rd1-063-points
description: 'family points: random design 63 of scripts/random_designs.py --seed 1 (attempt 0); base collinear,
  size 15.8; 3 explicit platform points, their centre 1.3 platform sizes from the working point; leg ranges mixed,
  max/min 6.2-7.46.'
base:
  B1: [9.4170063348, 6.01872946016]
  B2: [-5.64125183647, 1.24745357981]
  B3: [-13.0546611669, -1.10151804274]
platform:
  A: [-6.29516828209, -4.37638314365]
  B: [-1.72392578157, -4.37638314365]
  C: [-4.19549765013, -4.10606699347]
legs:
- {name: l1, base: B1, platform: A, min: 6.94594702355, max: 43.0343147572}
- {name: l2, base: B2, platform: C, min: 2.58345987903, max: 19.2827330715}
- {name: l3, base: B3, platform: B, min: 7.07363162141, max: 46.2665428199}
