# Held-out: the paper scenario with one sample (5 ms) of actuation delay, what an LCM round
# trip to a real arm costs (THEORY.md section 11).
duration: 5.0
faults:
  actuation_delay: 1
