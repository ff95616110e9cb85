# scenarios/iiwa14.yaml through Drake's iiwa LCM interface (THEORY.md section 11,
# docs/HARDWARE.md): the controller and a simulated iiwa (Drake's SimIiwaDriver in
# torque-only mode, which adds gravity compensation as a real iiwa in torque mode does)
# exchange only lcmt_iiwa_status and lcmt_iiwa_command messages, on the two sides of one
# in-process memq:// bus. The round trip costs one control sample (the torque computed
# at t_k acts from t_(k+1)); delay_compensation: 1 predicts the state one sample ahead
# (docs/ARMS.md, "Actuation delay"). Until the first status message the controller
# commands zero torque and does not adapt; if status stops for more than 0.05 s it
# commands zero torque for good.
#
#   afsnc-drake run scenarios/iiwa14_lcm.yaml --controller afsnc --out out/iiwa14_lcm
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
interface: {kind: lcm, lcm_url: "memq://", watchdog: 0.05}
controllers:
  smc: &iiwa_gains
    k1: [16.2, 114, 4.8, 23.5, 0.808, 0.618, 0.0196]
    k2: [0.162, 1.14, 0.048, 0.235, 0.00808, 0.00618, 0.000196]
    q_gain: [249, 1750, 73.9, 362, 12.4, 9.51, 0.301]
    xi0: 0.0
    delay_compensation: 1
  nnsmc: *iiwa_gains
  nnsmac: *iiwa_gains
  afsnc: *iiwa_gains
