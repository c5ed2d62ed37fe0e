inputs: [w, d]
outputs: [z, y]
blocks:
  - name: P
    gain: [[1, 0.5], [0, 1]]
    inputs: u
    outputs: y
  - {name: F, tf: {num: [1, 2], den: [1, 3]}, inputs: d, outputs: v}
sums:
  - u = w - y
  - z = v + d
ncon: 1
nmeas: 1
minimal: false
