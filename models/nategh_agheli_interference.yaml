name: nategh-agheli-interference
description: >-
  nategh-agheli-hexapod with legs of 65 mm diameter that must not collide, a design for casws's tests (not from the paper): 10 mm less than the 75.2 mm between neighbouring platform joints, so that interference bounds the slices below z = 750 mm and the tilted orientations. Lengths in mm.
base:
  B1: [305.4001, 111.1565, 0]
  B2: [-56.4357, 320.0625, 0]
  B3: [-248.9644, 208.906, 0]
  B4: [-248.9644, -208.906, 0]
  B5: [-56.4357, -320.0625, 0]
  B6: [305.4001, -111.1565, 0]
platform:
  P1: [92.1597, 84.4488, 0]
  P2: [27.055, 122.037, 0]
  P3: [-119.2146, 37.5882, 0]
  P4: [-119.2146, -37.5882, 0]
  P5: [27.055, -122.037, 0]
  P6: [92.1597, -84.4488, 0]
legs:
  - {name: l1, base: B1, platform: P1, min: 604.8652, max: 1100}
  - {name: l2, base: B2, platform: P2, min: 604.8652, max: 1100}
  - {name: l3, base: B3, platform: P3, min: 604.8652, max: 1100}
  - {name: l4, base: B4, platform: P4, min: 604.8652, max: 1100}
  - {name: l5, base: B5, platform: P5, min: 604.8652, max: 1100}
  - {name: l6, base: B6, platform: P6, min: 604.8652, max: 1100}
leg_diameter: 65
