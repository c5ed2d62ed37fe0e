inputs: r
outputs: y
blocks:
  - {name: P, gain: 1, inputs: u, outputs: y}
sums: [u = r + y]
