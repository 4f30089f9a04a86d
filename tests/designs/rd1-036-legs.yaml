name: rd1-036-legs
description: 'family legs: random design 36 of scripts/random_designs.py --seed 1 (attempt 0); base thin, size 2.29;
  platform triangle (obtuse, centred on the working point); leg ranges wide, max/min 4.15-6.45.'
base:
  B1: [-1.19837487293, -1.08573991708]
  B2: [0.927553286315, -0.237334083382]
  B3: [-0.540799906199, -0.37523505526]
platform:
  A: [-0.661198998919, -0.205934332213]
  B: [1.82525420916, -0.205934332213]
  C: [-1.16405521024, 0.411868664427]
legs:
- {name: l1, base: B1, platform: B, min: 1.15886992764, max: 7.47016573717}
- {name: l2, base: B2, platform: A, min: 0.464259835731, max: 1.92560620596}
- {name: l3, base: B3, platform: C, min: 0.631622333861, max: 3.2159951322}
