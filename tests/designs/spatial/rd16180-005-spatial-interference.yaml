name: rd16180-005-spatial-interference
description: 'family spatial-interference: random 6-6 platform 5 of scripts/random_designs.py --seed 16180 (attempt
  0); base radius 403.7, platform 197.6; leg ranges one ratio; leg diameter 81.42 (least distance 130.8 at the nominal
  pose).'
base:
  B1: [416.631, 80.2171, 0.0]
  B2: [-156.794, 402.783, 0.0]
  B3: [-279.496, 273.2, -0.0]
  B4: [-246.644, -338.938, -0.0]
  B5: [-84.3429, -408.698, 0.0]
  B6: [379.2, -90.93, -0.0]
platform:
  P1: [163.673, 116.628, -1.76999]
  P2: [50.4815, 185.058, 2.5988]
  P3: [-175.7, 70.6748, -5.01449]
  P4: [-189.353, -59.1831, 3.36833]
  P5: [34.6017, -207.65, -9.50704]
  P6: [138.915, -121.912, 7.71303]
legs:
- {name: l1, base: B1, platform: P1, min: 665.885, max: 1163.9}
- {name: l2, base: B2, platform: P2, min: 697.123, max: 1218.5}
- {name: l3, base: B3, platform: P3, min: 647.846, max: 1132.37}
- {name: l4, base: B4, platform: P4, min: 684.309, max: 1196.1}
- {name: l5, base: B5, platform: P5, min: 680.861, max: 1190.07}
- {name: l6, base: B6, platform: P6, min: 682.729, max: 1193.34}
leg_diameter: 81.4157
