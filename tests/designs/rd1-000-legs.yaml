name: rd1-000-legs
description: 'family legs: random design 0 of scripts/random_designs.py --seed 1 (attempt 0); base collinear, size
  1.12; platform triangle (generic, centred on the working point); leg ranges narrow, max/min 1.08-1.23.'
base:
  B1: [-0.424767927205, 0.253132094184]
  B2: [0.563353181718, -0.263499562611]
  B3: [0.761878302078, -0.367296921984]
platform:
  A: [-0.701359774306, -0.274212432215]
  B: [0.477903161555, -0.274212432215]
  C: [0.223456612752, 0.54842486443]
legs:
- {name: l1, base: B1, platform: B, min: 0.71508132591, max: 0.772640815671}
- {name: l2, base: B2, platform: C, min: 0.437156493845, max: 0.479399449947}
- {name: l3, base: B3, platform: A, min: 1.50408002861, max: 1.85378604499}
