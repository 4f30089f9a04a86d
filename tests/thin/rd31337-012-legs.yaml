name: rd31337-012-legs
description: 'family legs: random design 12 of scripts/random_designs.py --seed 31337 (attempt 0); base generic,
  size 76; platform triangle (obtuse, centred on the working point); leg ranges medium, max/min 1.54-2.15.'
base:
  B1: [2.72780859101, -42.9833888398]
  B2: [42.7343268409, 21.6027818149]
  B3: [-26.0983239573, -5.52122301906]
platform:
  A: [-1.67578398533, -1.01981054081]
  B: [6.561581872, -1.01981054081]
  C: [-4.88579788667, 2.03962108162]
legs:
- {name: l1, base: B1, platform: B, min: 41.6373400149, max: 64.185946384}
- {name: l2, base: B2, platform: C, min: 29.3832476912, max: 48.4370055173}
- {name: l3, base: B3, platform: A, min: 43.8201938453, max: 94.2247101724}
