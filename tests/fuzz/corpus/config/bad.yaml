leg: {l1: 0.05, l2: [1, 2]}
legs:
  - {leg: 9}
