# The held-out benchmark suite of the fair comparison (THEORY.md section 13, docs/FAIR_COMPARISON.md):
# afsnc-drake evaluate scenarios/fair/suite.yaml --gains DIR/best.yaml --seeds N --out OUT.
# None of these scenarios, and none of the seeds (1000 on), is used by tune.yaml.
scenarios:
  - paper                       # the paper's own scenario (20 s)
  - suite/min_jerk_2link.yaml
  - suite/fast_sine_2link.yaml
  - suite/step_2link.yaml
  - suite/payload_2link.yaml
  - suite/friction_2link.yaml
  - suite/noise_2link.yaml
  - suite/delay_2link.yaml
  - ../three_link.yaml          # docs/ARMS.md's 3-link scenario (20 s)
  - suite/min_jerk_3link.yaml
  - suite/fast_sine_3link.yaml
  - suite/step_3link.yaml
  - suite/payload_3link.yaml
  - suite/friction_3link.yaml
  - suite/noise_3link.yaml
  - suite/delay_3link.yaml
first_seed: 1000
initial_q_std: 0.02             # each seed perturbs q(0) by N(0, 0.02^2) rad per joint
