inputs: r
outputs: [y, e]
blocks:
  - {name: G, tf: {num: [1], den: [1, 0.4, 1]}, inputs: u, outputs: y}
  - {name: K, gain: 2, inputs: e, outputs: u}
sums: [e = r - y]
