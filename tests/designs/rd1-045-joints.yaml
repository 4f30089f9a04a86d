name: rd1-045-joints
description: 'family joints: random design 45 of scripts/random_designs.py --seed 1 (attempt 0); base generic, size
  1.67; platform triangle (obtuse, centred on the working point); leg ranges mixed, max/min 1.05-5.08; 2 passive-joint
  limits.'
base:
  B1: [-1.14220353744, -1.17837583889]
  B2: [0.506732384599, -0.936824351776]
  B3: [-0.598504675774, 0.64989449875]
platform:
  A: [-0.077621312663, -0.0756323997063]
  B: [0.304322578788, -0.0756323997063]
  C: [-0.226701266125, 0.151264799413]
legs:
- {name: l1, base: B1, platform: C, min: 0.233530989419, max: 1.18696288902}
- {name: l2, base: B2, platform: A, min: 0.627818109063, max: 0.661040430079}
- {name: l3, base: B3, platform: B, min: 0.39674766885, max: 1.82831726889}
joint_limits:
- {leg: l2, at: base, min: 83.67773deg, max: 152.7649797deg}
- {leg: l3, at: base, min: -166.3348751deg, max: -132.4707747deg}
