name: rd1-002-orientation
description: 'family orientation: random design 2 of scripts/random_designs.py --seed 1 (attempt 0); base thin,
  size 0.622; platform triangle (thin, centred on the working point); leg ranges medium, max/min 1.8-2.36; orientation
  limits 193 deg wide.'
base:
  B1: [0.36345231949, 0.0156565165108]
  B2: [-0.155245577181, -0.327279746561]
  B3: [0.152098901873, -0.192326146438]
platform:
  A: [-0.401752634576, -0.0229234784748]
  B: [0.380838634444, -0.0229234784748]
  C: [0.0209140001317, 0.0458469569495]
legs:
- {name: l1, base: B1, platform: B, min: 0.492715873323, max: 1.1604201222}
- {name: l2, base: B2, platform: C, min: 0.0838001637846, max: 0.150425192447}
- {name: l3, base: B3, platform: A, min: 0.528510537308, max: 0.965298522218}
orientation: [-88.87378829deg, 104.2247657deg]
