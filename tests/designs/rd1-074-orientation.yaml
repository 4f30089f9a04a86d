name: rd1-074-orientation
description: 'family orientation: random design 74 of scripts/random_designs.py --seed 1 (attempt 0); base thin,
  size 13.4; platform triangle (obtuse, working point C); leg ranges wide, max/min 4.05-8.62; orientation limits
  74.2 deg wide.'
base:
  B1: [0.757864147521, -3.33469995653]
  B2: [7.22178341747, 8.42882574297]
  B3: [3.87457159911, 4.19808616398]
triangle: {r1: 8.9276772143, r2: 12.7640748232, r3: 4.61498812697, mu: 138.7149792deg, working_point: C}
legs:
- {name: l1, base: B1, platform: B, min: 9.59255369248, max: 61.1756611633}
- {name: l2, base: B2, platform: A, min: 5.28917131972, max: 21.4073619563}
- {name: l3, base: B3, platform: C, min: 1.11494976058, max: 9.61548844825}
orientation: [84.12111609deg, 158.3059627deg]
