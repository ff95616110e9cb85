# Tuned gains (afsnc-drake tune, THEORY.md section 13) on paper.
# budget 48 trials per controller (tpe, seed 0); multipliers in [1/4, 4] of each gain
# smc: trial 23, objective 1.5449 (its scenario gains: 2.9339); k1 x1.969, k2 x0.294, lam x3.736
# nnsmc: trial 44, objective 1.0790 (its scenario gains: 3.5377); k1 x1.918, k2 x0.598, lam x3.756, q_gain x0.377
# nnsmac: trial 29, objective 1.0932 (its scenario gains: 1.7863); k1 x1.212, k2 x0.359, lam x2.668, q_gain x0.969
# afsnc: trial 39, objective 1.0240 (its scenario gains: 1.3433); k1 x1.412, k2 x0.329, phi1 x1.884, phi2 x2.344, q_gain x0.693
name: paper-tuned
duration: 20.0
control_period: 0.005
plant:
  model: models/two_link_arm.urdf
  gravity: 9.8
  viscous_friction: [0.0, 0.0]
  coulomb_friction: [0.0, 0.0]
  time_step: 0.0
initial_state:
  q: [0.09, -0.09]
  v: [0.0, 0.0]
reference:
  amplitude: [0.1, 0.1]
  frequency: [0.5, 0.5]
  phase: [1.5707963267948966, 0.0]
  offset: [0.0, 0.0]
disturbance:
  offset: [0.5, 0.5]
  amplitude: [0.4, 0.4]
  frequency: [1.0, 1.0]
  phase: [0.0, 1.5707963267948966]
faults:
  effectiveness: 1.0
  fault_time: 0.0
  seed: 0
  actuation_delay: 0
controllers:
  smc:
    k1: 29.536378358331625
    k2: 10.285691160914746
    lam: 74.71608778589193
    phi1: 20.0
    phi2: 3.0
    r: 0.6
    q_gain: 20.0
    num_centers: 12
    width: 1.4142135623730951
    c_span: 1.5
    xi0: 10.0
    gamma_xi: 0.0
    sigma_xi: 0.0
    xi_max: 100.0
    switching: sign
    boundary: 0.05
    anti_windup: false
    leakage: none
    sigma_w: 0.0
    dead_zone: 0.0
    delay_compensation: 0
  nnsmc:
    k1: 28.775146305102204
    k2: 0.597738490626318
    lam: 75.11049643029645
    phi1: 20.0
    phi2: 3.0
    r: 0.6
    q_gain: 7.54214079962777
    num_centers: 12
    width: 1.4142135623730951
    c_span: 1.5
    xi0: 10.0
    gamma_xi: 0.0
    sigma_xi: 0.0
    xi_max: 100.0
    switching: sign
    boundary: 0.05
    anti_windup: false
    leakage: none
    sigma_w: 0.0
    dead_zone: 0.0
    delay_compensation: 0
  nnsmac:
    k1: 18.17763117537181
    k2: 0.35918903691311005
    lam: 53.366623317368024
    phi1: 20.0
    phi2: 3.0
    r: 0.6
    q_gain: 19.375420959393708
    num_centers: 12
    width: 1.4142135623730951
    c_span: 1.5
    xi0: 10.0
    gamma_xi: 0.0
    sigma_xi: 0.0
    xi_max: 100.0
    switching: sign
    boundary: 0.05
    anti_windup: false
    leakage: none
    sigma_w: 0.0
    dead_zone: 0.0
    delay_compensation: 0
  afsnc:
    k1: 21.187398790809958
    k2: 0.32940234894593057
    lam: 20.0
    phi1: 37.685741876735634
    phi2: 7.033198674188315
    r: 0.6
    q_gain: 13.851531812495386
    num_centers: 12
    width: 1.4142135623730951
    c_span: 1.5
    xi0: 10.0
    gamma_xi: 0.0
    sigma_xi: 0.0
    xi_max: 100.0
    switching: sign
    boundary: 0.05
    anti_windup: false
    leakage: none
    sigma_w: 0.0
    dead_zone: 0.0
    delay_compensation: 0
interface:
  kind: direct
  lcm_url: memq://
  watchdog: 0.05
