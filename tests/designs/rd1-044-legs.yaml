name: rd1-044-legs
description: 'family legs: random design 44 of scripts/random_designs.py --seed 1 (attempt 0); base thin, size 43.7;
  platform triangle (generic, working point centroid); leg ranges medium, max/min 1.48-1.81.'
base:
  B1: [-19.0467794225, -12.8519684102]
  B2: [23.8781972381, -4.56575830674]
  B3: [8.18102044964, 0.803252481896]
triangle: {r1: 53.3679398522, r2: 84.7062835117, r3: 76.4723048332, mu: 79.26054871deg, working_point: centroid}
legs:
- {name: l1, base: B1, platform: B, min: 1.72985080288, max: 2.57801288399}
- {name: l2, base: B2, platform: A, min: 35.8471562012, max: 64.7613737603}
- {name: l3, base: B3, platform: C, min: 51.6311233794, max: 76.6086404963}
