name: rd1-016-legs
description: 'family legs: random design 16 of scripts/random_designs.py --seed 1 (attempt 0); base obtuse, size
  0.054; platform triangle (generic, centred on the working point); leg ranges wide, max/min 3.62-9.93.'
base:
  B1: [0.00574754842295, -0.0108381889632]
  B2: [-0.0361207644691, 0.0232271977412]
  B3: [0.0233451751684, -0.0329842834544]
platform:
  A: [-0.00101748317397, -0.0013948467623]
  B: [0.00251131345382, -0.0013948467623]
  C: [-0.00149383027985, 0.00278969352459]
legs:
- {name: l1, base: B1, platform: B, min: 0.00246264637339, max: 0.0244646275586}
- {name: l2, base: B2, platform: A, min: 0.0280013037424, max: 0.101498005219}
- {name: l3, base: B3, platform: C, min: 0.00602863312389, max: 0.0286771349629}
