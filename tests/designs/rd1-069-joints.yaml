name: rd1-069-joints
description: 'family joints: random design 69 of scripts/random_designs.py --seed 1 (attempt 0); base generic, size
  0.0639; platform triangle (obtuse, centred on the working point); leg ranges mixed, max/min 2.51-5.57; 2 passive-joint
  limits.'
base:
  B1: [-0.00574687402526, -0.0506525529353]
  B2: [0.00732752383649, 0.011899320737]
  B3: [-0.0437096957601, 0.00263651760998]
platform:
  A: [-0.00836029069075, -0.0124943720866]
  B: [0.0380314106091, -0.0124943720866]
  C: [-0.0296711199183, 0.0249887441731]
legs:
- {name: l1, base: B1, platform: C, min: 0.0168885585018, max: 0.0941450431101}
- {name: l2, base: B2, platform: B, min: 0.0329788915237, max: 0.0826444852526}
- {name: l3, base: B3, platform: A, min: 0.0380693692788, max: 0.174356008266}
joint_limits:
- {leg: l3, at: base, max: -81.10409518deg}
- {leg: l2, at: platform, max: -61.15827186deg}
