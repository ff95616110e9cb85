# Equal-budget tuning of the four controllers (THEORY.md section 13, docs/FAIR_COMPARISON.md):
# afsnc-drake tune scenarios/fair/tune.yaml --out DIR.
budget: 48                      # trials per controller, the same for all four
batch: 8                        # trials per controller per round
startup_trials: 10              # random trials before TPE
sampler: tpe
seed: 0
relative_range: 4.0             # every tuned gain: its scenario value x [1/4, 4], log-uniform
space:                          # the gains of each law (THEORY.md section 4); see afsnc_drake/studies/tune_config.py
  smc: [k1, k2, lam]
  nnsmc: [k1, k2, lam, q_gain]
  nnsmac: [k1, k2, lam, q_gain]
  afsnc: [k1, k2, phi1, phi2, q_gain]
training:
  scenarios: [train/sine_2link.yaml, train/uniform_2link.yaml, train/sine_3link.yaml]
  seeds: [0, 1]
  duration: 4.0
  initial_q_std: 0.02
objective:                      # J = rms/0.01 + 0.1 tau_rms/10 + 0.1 tv_per_s/1000, <= 100
  rms_scale: 0.01               # rad
  torque_weight: 0.1
  torque_scale: 10.0            # N m
  chattering_weight: 0.1
  chattering_scale: 1000.0      # N m/s
  failure_cost: 100.0           # a run that diverges
gains_scenario: paper           # best.yaml: the paper scenario with the tuned gains
