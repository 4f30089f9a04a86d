name: rd1-071-points
description: 'family points: random design 71 of scripts/random_designs.py --seed 1 (attempt 0); base thin, size
  0.985; 2 explicit platform points (two legs share A or B), their centre 1.7 platform sizes from the working point;
  leg ranges wide, max/min 3.91-9.8.'
base:
  B1: [-0.437445319739, 0.407721380954]
  B2: [0.388609007473, -0.129079102191]
  B3: [-0.0308814807249, 0.224000404165]
platform:
  A: [0.220590518608, -0.432733033284]
  B: [0.00119451026881, -0.693518201274]
legs:
- {name: l1, base: B1, platform: A, min: 1.08995707472, max: 10.6841774887}
- {name: l2, base: B2, platform: A, min: 0.20212532688, max: 0.789559038366}
- {name: l3, base: B3, platform: B, min: 0.879908218109, max: 6.16517773729}
