name: rd1-003-points
description: 'family points: random design 3 of scripts/random_designs.py --seed 1 (attempt 0); base generic, size
  0.0114; 3 explicit platform points, their centre 1.3 platform sizes from the working point; leg ranges narrow,
  max/min 1.17-1.19.'
base:
  B1: [-0.00321868514302, -0.00713788434883]
  B2: [0.00816319909974, -0.00694805982957]
  B3: [0.00195703746798, 0.00580910819647]
platform:
  A: [-0.0055851181318, 0.00315579996425]
  B: [-0.000446268751468, 0.00315579996425]
  C: [-0.00485379098214, 0.00976260849253]
legs:
- {name: l1, base: B1, platform: C, min: 0.0128579186784, max: 0.0153237782566}
- {name: l2, base: B2, platform: B, min: 0.00685084031269, max: 0.00799904331279}
- {name: l3, base: B3, platform: A, min: 0.00613433490031, max: 0.00723223413149}
