name: nategh-agheli-cones
description: >-
  nategh-agheli-hexapod with cones on its spherical joints, a design for casws's tests (not from the paper): each base cone is 30deg about its leg's direction at the home pose (0, 0, 800) mm (rounded to 4 digits), each platform cone 40deg about the platform's normal (0, 0, 1), so that the cones bound the low slices and the orientation workspaces. Lengths in mm.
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
joint_limits:
  - {leg: l1, at: base, axis: [-0.2574, -0.0322, 0.9658], max: 30deg}
  - {leg: l2, at: base, axis: [0.1008, -0.2391, 0.9658], max: 30deg}
  - {leg: l3, at: base, axis: [0.1566, -0.2068, 0.9658], max: 30deg}
  - {leg: l4, at: base, axis: [0.1566, 0.2068, 0.9658], max: 30deg}
  - {leg: l5, at: base, axis: [0.1008, 0.2391, 0.9658], max: 30deg}
  - {leg: l6, at: base, axis: [-0.2574, 0.0322, 0.9658], max: 30deg}
  - {leg: l1, at: platform, axis: [0, 0, 1], max: 40deg}
  - {leg: l2, at: platform, axis: [0, 0, 1], max: 40deg}
  - {leg: l3, at: platform, axis: [0, 0, 1], max: 40deg}
  - {leg: l4, at: platform, axis: [0, 0, 1], max: 40deg}
  - {leg: l5, at: platform, axis: [0, 0, 1], max: 40deg}
  - {leg: l6, at: platform, axis: [0, 0, 1], max: 40deg}
