# A 3-joint version of the paper scenario (docs/ARMS.md): the planar point-mass arm of
# models/three_link_arm.urdf (1 kg at the end of each 1 m link, written by
# `python -m afsnc_drake.model.models_gen 3`), qd = 0.1 (cos, sin, cos)(0.5 t), the paper's
# sinusoidal disturbance on every joint, 20 s at T = 5 ms.
duration: 20.0
control_period: 0.005
plant:
  model: models/three_link_arm.urdf
  gravity: 9.8
initial_state: {q: [0.09, -0.09, 0.09], v: 0.0}
reference:
  amplitude: 0.1
  frequency: 0.5
  phase: [1.5707963267948966, 0.0, 1.5707963267948966]
  offset: 0.0
disturbance: !Sinusoidal
  offset: 0.5
  amplitude: 0.4
  frequency: 1.0
  phase: [0.0, 1.5707963267948966, 3.141592653589793]
controllers:
  # SMC needs K2 above the gravity + disturbance bound of each joint to slide, as on the
  # 2-link arm (THEORY.md section 4: 35 against ~30.4 N m). Near the horizontal, the gravity torque on
  # joint i is 9.8 * sum over the masses beyond joint i of their distance to joint i:
  # 58.8, 29.4 and 9.8 N m, plus 0.9 N m of disturbance. The same 15 % margin as the
  # paper's 35 / 30.4 gives:
  smc: {k2: [68.7, 34.9, 12.3]}
  # SMC keeps the paper's K1 = 15 (its best of the settings in docs/ARMS.md).
  # The network controllers need more K1 on the joints that carry more inertia: with the
  # paper's K1 = 15 the network-adaptive loop of joint 1 (M11 = 14 kg m^2 at q = 0, against
  # 5 on the paper's arm) oscillates at about 0.5 Hz and grows to 0.12 rad. K1 = (45, 25,
  # 10) damps it; with xi = 10 the sampled-loop radius of T M^-1 (K1 + xi) is 1.46 at
  # q = 0, below the limit of 2 (docs/ARMS.md).
  nnsmc: {k1: [45.0, 25.0, 10.0]}
  nnsmac: {k1: [45.0, 25.0, 10.0]}
  afsnc: {k1: [45.0, 25.0, 10.0]}
