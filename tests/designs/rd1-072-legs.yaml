name: rd1-072-legs
description: 'family legs: random design 72 of scripts/random_designs.py --seed 1 (attempt 0); base generic, size
  0.268; platform triangle (obtuse, centred on the working point); leg ranges medium, max/min 1.56-1.84.'
base:
  B1: [-0.083743248943, 0.15444521204]
  B2: [0.0776442657763, -0.0589589701589]
  B3: [0.0753556617456, 0.132863483567]
platform:
  A: [-0.0366342156171, -0.019768088065]
  B: [0.0954131913325, -0.019768088065]
  C: [-0.0587789757154, 0.0395361761299]
legs:
- {name: l1, base: B1, platform: A, min: 0.173616807426, max: 0.270172889623}
- {name: l2, base: B2, platform: B, min: 0.151138651689, max: 0.246047240888}
- {name: l3, base: B3, platform: C, min: 0.19836049126, max: 0.36532036382}
