# A realistic spatial 7-DOF arm: the KUKA LBR iiwa 14 of models/iiwa14.urdf (manufacturer
# kinematics, limits and torques; identified link masses; see the file), tracking a
# joint-space sinusoid qd_i = q*_i + 0.25 sin(0.8 t) about the bent pose
# q* = (0, 0.6, 0, -1.2, 0, 0.8, 0) rad, 20 s at T = 5 ms. Start on the path at rest.
#
# The paper's gains do not work here (docs/ARMS.md): the sampled loop is stable only while
# the spectral radius of T M(q)^-1 (K1 + xi) stays below 2, and the iiwa's effective joint
# inertias 1 / (M^-1)_ii at q* span 1.63 kg m^2 (A2) down to 2.8e-4 kg m^2 (A7, the bare
# flange). So:
#   xi0 = 0          xi is one scalar for all joints: it would have to fit A7 (< 0.1).
#   k1 = 0.35 I_eff / T per joint (afsnc_drake.model.gains.inertia_scaled_k1): the coupling of
#                    the roll joints raises the radius to 0.35 * 3.79 = 1.33 on this path
#                    (it bursts once the radius passes 2: at 0.6 I_eff / T, at t = 5.5 s).
#   k2 = 0.01 k1     the relay's chatter is about K2 T^2 / I = 0.01 * 0.35 * T rad.
#   q_gain = 2 k1 / |phi|^2 with |phi(x*)|^2 = 0.13: the network (which must learn the
#                    57 N m of gravity on A2) integrates s at 2 rad/s relative to K1.
# The same gains are given to all four controllers (SMC ignores q_gain, SMC and NNSMC xi).
duration: 20.0
control_period: 0.005
plant:
  model: models/iiwa14.urdf
  gravity: 9.81
initial_state: {q: [0.0, 0.6, 0.0, -1.2, 0.0, 0.8, 0.0], v: 0.0}
reference:
  amplitude: 0.25
  frequency: 0.8
  phase: 0.0
  offset: [0.0, 0.6, 0.0, -1.2, 0.0, 0.8, 0.0]
disturbance: !NoDisturbance {}
controllers:
  smc: &iiwa_gains
    k1: [16.2, 114, 4.8, 23.5, 0.808, 0.618, 0.0196]
    k2: [0.162, 1.14, 0.048, 0.235, 0.00808, 0.00618, 0.000196]
    q_gain: [249, 1750, 73.9, 362, 12.4, 9.51, 0.301]
    xi0: 0.0
  nnsmc: *iiwa_gains
  nnsmac: *iiwa_gains
  afsnc: *iiwa_gains
