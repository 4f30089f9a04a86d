name: rd1-055-points
description: 'family points: random design 55 of scripts/random_designs.py --seed 1 (attempt 0); base obtuse, size
  0.842; 2 explicit platform points (two legs share A or B), their centre 1.3 platform sizes from the working point;
  leg ranges wide, max/min 3.97-6.32.'
base:
  B1: [-0.107701700548, -0.0264482653136]
  B2: [-0.229805089444, -0.859591230861]
  B3: [0.135434665253, 0.352907431388]
platform:
  A: [0.191544461076, -0.232216842394]
  B: [0.0563718474263, -0.131100966238]
legs:
- {name: l1, base: B1, platform: A, min: 0.211862877767, max: 1.33865022449}
- {name: l2, base: B2, platform: A, min: 0.278218924898, max: 1.10520441532}
- {name: l3, base: B3, platform: B, min: 0.162737880102, max: 0.831038332403}
