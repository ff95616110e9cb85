# Held-out: a minimum-jerk move of the 3-link arm, (0, 0, 0) -> (0.5, -0.4, 0.3) rad from
# t = 0.5 s over 1.5 s; the disturbance and hand-set gains of scenarios/three_link.yaml.
duration: 10.0
plant: {model: models/three_link_arm.urdf, gravity: 9.8}
initial_state: {q: 0.0, v: 0.0}
reference: !MinimumJerk {start: 0.0, goal: [0.5, -0.4, 0.3], start_time: 0.5, move_time: 1.5}
disturbance: !Sinusoidal
  offset: 0.5
  amplitude: 0.4
  frequency: 1.0
  phase: [0.0, 1.5707963267948966, 3.141592653589793]
controllers:
  smc: {k2: [68.7, 34.9, 12.3]}
  nnsmc: {k1: [45.0, 25.0, 10.0]}
  nnsmac: {k1: [45.0, 25.0, 10.0]}
  afsnc: {k1: [45.0, 25.0, 10.0]}
