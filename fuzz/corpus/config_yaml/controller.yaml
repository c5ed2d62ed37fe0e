# a partial configuration
controller:
  sample_time: 2e-4
synthesis:
  suboptimality: 1.05
performance: {peak_sensitivity: 1.5}
