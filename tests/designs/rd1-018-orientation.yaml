name: rd1-018-orientation
description: 'family orientation: random design 18 of scripts/random_designs.py --seed 1 (attempt 0); base thin,
  size 0.0116; platform triangle (thin, centred on the working point); leg ranges medium, max/min 1.33-1.85; orientation
  limits 10 deg wide.'
base:
  B1: [0.0053642898015, -0.00384248166732]
  B2: [-0.00243263075602, 0.00478376600753]
  B3: [0.00084363494621, -0.00140843501845]
platform:
  A: [-0.000563914498968, -6.42740142692e-05]
  B: [0.000275597157841, -6.42740142692e-05]
  C: [0.000288317341127, 0.000128548028538]
legs:
- {name: l1, base: B1, platform: A, min: 0.00303878089545, max: 0.00499672939691}
- {name: l2, base: B2, platform: C, min: 0.00932441822476, max: 0.0123971595683}
- {name: l3, base: B3, platform: B, min: 0.00199719861483, max: 0.00368640262176}
orientation: [-26.48967799deg, -16.48208184deg]
