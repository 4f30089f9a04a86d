name: rd777-071-points
description: 'family points: random design 71 of scripts/random_designs.py --seed 777 (attempt 0); base generic,
  size 0.0137; 2 explicit platform points (two legs share A or B), their centre 0.63 platform sizes from the working
  point; leg ranges medium, max/min 1.61-2.14.'
base:
  B1: [-0.00243362160045, 0.00298529881169]
  B2: [0.00585098554331, -0.00788512533566]
  B3: [0.00734477105032, 0.00303781994209]
platform:
  A: [0.00181558681011, -0.00198863317692]
  B: [0.00133599346036, 0.000670510669476]
legs:
- {name: l1, base: B1, platform: A, min: 0.00377080006926, max: 0.0063650279918}
- {name: l2, base: B2, platform: A, min: 0.00897081164393, max: 0.014406376625}
- {name: l3, base: B3, platform: B, min: 0.00462987294977, max: 0.00990832565659}
