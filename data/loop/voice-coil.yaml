# kestrel design --config data/loop/voice-coil.yaml --out out/voice-coil
# A voice-coil tip-tilt actuator (data/frf/voice-coil: five SYNTHETIC runs, a batch of
# actuators with three lightly damped flexible modes from 808 Hz up and a 40 us delay). The
# nominal is the suspension mode alone; W1 covers the flexible modes, their spread and the delay.
# The crossover target sits well below the first flexible mode; see docs/user-guide.md for what
# a higher one gives (not certified, with the numbers).
recipe: loop
description: voice-coil tip-tilt actuator, 5 runs, single loop
plant:
  frf: [../frf/voice-coil/run1.csv, ../frf/voice-coil/run2.csv, ../frf/voice-coil/run3.csv,
        ../frf/voice-coil/run4.csv, ../frf/voice-coil/run5.csv]
  nominal: ../frf/voice-coil/nominal.json
# W1 order 6: the automatic search (max_order: 6) picks the same weight (no order reaches the 6 dB
# target; the excess lower bound is 11.4 dB) in twice the time.
uncertainty: {form: additive, order: 6}
performance: {dc_gain: 1000, crossover_hz: 25, hf_gain: 0.5}
effort: {gain: 0.01}
controller: {sample_time: 5.0e-5, computation_delay: 1}
