name: rd4242-027-points
description: 'family points: random design 27 of scripts/random_designs.py --seed 4242 (attempt 0); base obtuse,
  size 0.0276; 2 explicit platform points (two legs share A or B), their centre 1.7 platform sizes from the working
  point; leg ranges medium, max/min 1.73-2.43.'
base:
  B1: [0.000111255245928, -0.00433873975665]
  B2: [0.0270138137525, 0.00161700118453]
  B3: [-0.0107574271643, 0.00650778244807]
platform:
  A: [-0.0330350118121, -0.011427544608]
  B: [-0.0173359970887, -0.0163772249069]
legs:
- {name: l1, base: B1, platform: A, min: 0.0324441239476, max: 0.0787060905023}
- {name: l2, base: B2, platform: A, min: 0.0389759024048, max: 0.067561181821}
- {name: l3, base: B3, platform: B, min: 0.01749753664, max: 0.033475517963}
