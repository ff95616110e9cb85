# The paper scenario on an arm whose actuators saturate, with the robust adaptation of
# THEORY.md section 10 on the three network controllers (docs/ROBUSTNESS.md section 3.2
# measures what each setting buys and costs). Everything else is the paper's.
#
# - faults.torque_limit: the actuators' limits, 40 / 15 N m (1.4 / 1.5 times the torque
#   that holds the arm against gravity at q = 0). Anti-windup needs a limit, and no real
#   arm is without one; the controllers, which have none of their own, are given this
#   one. Put your arm's ratings here.
# - anti_windup: no adaptation of a joint (nor of xi) while its torque is saturated in the
#   direction of s. It costs nothing while nothing saturates.
# - leakage: sigma, sigma_w = 0.001: the weights leak with time constant
#   1 / (q_gain sigma_w) = 50 s, slow against the learning (about a second). It stops the
#   drift of the weights at a set point under sensor noise (docs/ROBUSTNESS.md section
#   3.3). Its bias is a residual s of about sigma_w |f| / ||phi||^2: 0.3-1 mrad of final
#   error for NNSMAC, < 0.1 mrad for AFSNC, up to 2.5 mrad for NNSMC (section 3.2).
#   T q_gain sigma_w = 1e-4, far inside the discrete-time bound 2 whatever s does
#   (e-modification's rate grows with ||s||, so it has no such margin; THEORY.md
#   section 10).
# - w_max: [100, 40]: a hard bound on each weight column, so |f_hat_i| <= ||phi||_max
#   w_max_i = 1.705 w_max_i, i.e. 170 / 68 N m, over four times the torque limits: an
#   estimate beyond that is wind-up. It sits above every weight norm the fault study's
#   runs needed (at most 89 / 34, NNSMC learning a 50 % loss of effectiveness).
# - dead_zone: 0 (off): the leak already bounds the noise-driven drift, and a dead zone
#   of the size of the noise in s would cost a residual error of about dead_zone / lam.
faults:
  torque_limit: [40.0, 15.0]
controllers:
  nnsmc: {anti_windup: true, leakage: sigma, sigma_w: 0.001, w_max: [100.0, 40.0]}
  nnsmac: {anti_windup: true, leakage: sigma, sigma_w: 0.001, w_max: [100.0, 40.0]}
  afsnc: {anti_windup: true, leakage: sigma, sigma_w: 0.001, w_max: [100.0, 40.0]}
