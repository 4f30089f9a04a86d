name: rd4711-003-wide-platform
description: 'family wide-platform: random design 3 of scripts/random_designs.py --seed 4711 (attempt 0); base near-collinear,
  size 0.634; platform triangle (generic, working point A); leg ranges medium, max/min 1.44-2.17.'
base:
  B1: [-0.218083833739, -0.375464916885]
  B2: [0.0300417235987, 0.207849797146]
  B3: [0.143086399855, 0.478840747224]
triangle: {r1: 1.3174306233, r2: 1.5930149807, r3: 1.75417306136, mu: 60.51328962deg, working_point: A}
legs:
- {name: l1, base: B1, platform: A, min: 0.651183793658, max: 1.03148373518}
- {name: l2, base: B2, platform: C, min: 1.75680734944, max: 2.5379318899}
- {name: l3, base: B3, platform: B, min: 1.05004565288, max: 2.27439259695}
