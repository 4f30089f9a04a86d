name: rd16180-008-spatial-interference
description: 'family spatial-interference: random 6-6 platform 8 of scripts/random_designs.py --seed 16180 (attempt
  0); base radius 1395, platform 691.3; leg ranges one ratio; leg diameter 223.4 (least distance 624.9 at the nominal
  pose).'
base:
  B1: [1309.71, 309.617, 0.0]
  B2: [-260.495, 1437.56, 0.0]
  B3: [-1000.03, 817.51, 0.0]
  B4: [-969.681, -869.789, -0.0]
  B5: [-189.695, -1413.24, -0.0]
  B6: [1142.58, -586.27, -0.0]
platform:
  P1: [508.987, 429.574, -23.0436]
  P2: [-40.4343, 726.71, -4.22939]
  P3: [-633.284, 387.603, -25.0898]
  P4: [-686.092, -270.981, 15.6807]
  P5: [108.458, -676.552, -20.7662]
  P6: [640.945, -338.954, 4.26262]
legs:
- {name: l1, base: B1, platform: P1, min: 2831.87, max: 5508.97}
- {name: l2, base: B2, platform: P2, min: 2863.92, max: 5571.3}
- {name: l3, base: B3, platform: P3, min: 2781.95, max: 5411.85}
- {name: l4, base: B4, platform: P4, min: 2731.96, max: 5314.6}
- {name: l5, base: B5, platform: P5, min: 2684.68, max: 5222.63}
- {name: l6, base: B6, platform: P6, min: 2722.13, max: 5295.47}
leg_diameter: 223.431
