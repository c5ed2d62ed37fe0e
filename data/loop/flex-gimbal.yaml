# kestrel design --config data/loop/flex-gimbal.yaml --out out/flex-gimbal
# A flexible single-axis gimbal (data/frf/flex-gimbal: five SYNTHETIC runs, rigid body with
# bearing friction, flexible modes near 85 Hz and 230 Hz with a few percent spread, 0.4 ms
# delay). No nominal model is given: it is identified from the runs (modes and delay included),
# and W1 covers the relative spread of the runs about it (multiplicative: the
# spread of a rigid body is a relative one). The crossover target sits near 1/6 of the first mode.
recipe: loop
description: flexible single-axis gimbal, 5 runs, single loop, identified nominal
plant:
  frf: [../frf/flex-gimbal/run1.csv, ../frf/flex-gimbal/run2.csv, ../frf/flex-gimbal/run3.csv,
        ../frf/flex-gimbal/run4.csv, ../frf/flex-gimbal/run5.csv]
  nominal_order: auto
# W1 order 6: the automatic search (max_order: 6) picks the same weight in twice the time.
uncertainty: {form: multiplicative, order: 6}
performance: {dc_gain: 1000, crossover_hz: 15, hf_gain: 0.5}
effort: {gain: 0.001}
controller: {sample_time: 5.0e-4, computation_delay: 1}
