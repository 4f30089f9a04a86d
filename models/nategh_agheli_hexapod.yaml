name: nategh-agheli-hexapod
description: >-
  The hexapod machine tool of Nategh and Agheli (2009): the nominal kinematic parameters of their calibration study (base joints on a circle of 325 mm at +-20deg about 0, 120 and 240deg; platform joints on a circle of 125 mm at +-17.5deg about 60, 180 and 300deg; all at z = 0), leg i from base joint i to platform joint i, 604.8652 mm (their nominal leg length) to 1100 mm, as issue 24 gives them. Lengths in mm.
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
