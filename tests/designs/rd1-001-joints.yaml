name: rd1-001-joints
description: 'family joints: random design 1 of scripts/random_designs.py --seed 1 (attempt 0); base obtuse, size
  0.213; platform triangle (obtuse, centred on the working point); leg ranges narrow, max/min 1.06-1.26; 4 passive-joint
  limits.'
base:
  B1: [0.0677918675287, -0.031940382193]
  B2: [-0.120560665617, -0.1304632063]
  B3: [0.169095917142, -0.0216863372186]
platform:
  A: [-0.00895707543959, -0.0123080145934]
  B: [0.0444187123436, -0.0123080145934]
  C: [-0.035461636904, 0.0246160291869]
legs:
- {name: l1, base: B1, platform: C, min: 0.128000418403, max: 0.161660091019}
- {name: l2, base: B2, platform: B, min: 0.0699629602604, max: 0.0808499417765}
- {name: l3, base: B3, platform: A, min: 0.200899152316, max: 0.211977790694}
joint_limits:
- {leg: l1, at: platform, max: 29.11312986deg}
- {leg: l2, at: base, min: -141.2748874deg, max: -22.78200104deg}
- {leg: l3, at: platform, min: -97.41326632deg, max: -22.22066999deg}
- {leg: l3, at: base, min: 119.0968151deg}
