name: rd31337-020-legs
description: 'family legs: random design 20 of scripts/random_designs.py --seed 31337 (attempt 0); base thin, size
  0.202; platform triangle (obtuse, centred on the working point); leg ranges wide, max/min 3.44-4.72.'
base:
  B1: [-0.105921708202, 0.0116440159117]
  B2: [0.0458757638806, -0.12098029165]
  B3: [-0.00128771369889, -0.0545336564165]
platform:
  A: [-0.00824197935851, -0.0188887457633]
  B: [0.0791049032539, -0.0188887457633]
  C: [-0.0708629238954, 0.0377774915266]
legs:
- {name: l1, base: B1, platform: B, min: 0.082488311097, max: 0.357383909292}
- {name: l2, base: B2, platform: A, min: 0.0969611751133, max: 0.33391759407}
- {name: l3, base: B3, platform: C, min: 0.047581333434, max: 0.224576176092}
