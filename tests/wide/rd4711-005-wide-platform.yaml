name: rd4711-005-wide-platform
description: 'family wide-platform: random design 5 of scripts/random_designs.py --seed 4711 (attempt 0); base thin,
  size 24.9; platform triangle (generic, working point C); leg ranges medium, max/min 1.16-1.26.'
base:
  B1: [-0.305556148662, -20.5340252338]
  B2: [4.88495580081, 3.79855102131]
  B3: [-0.0337185446553, -3.67564172177]
triangle: {r1: 43.8537173051, r2: 36.8908375689, r3: 50.6673853049, mu: 45.2350563deg, working_point: C}
legs:
- {name: l1, base: B1, platform: B, min: 23.2455583715, max: 27.9342905496}
- {name: l2, base: B2, platform: A, min: 53.788659299, max: 67.7146950917}
- {name: l3, base: B3, platform: C, min: 2.33767597272, max: 2.71883701636}
