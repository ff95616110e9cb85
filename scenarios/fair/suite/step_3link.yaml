# Held-out: scenarios/three_link.yaml's reference with a step disturbance: 0.5 N m, then
# 3 / 2 / 1 N m from t = 5 s.
duration: 10.0
plant: {model: models/three_link_arm.urdf, gravity: 9.8}
initial_state: {q: [0.09, -0.09, 0.09], v: 0.0}
reference:
  amplitude: 0.1
  frequency: 0.5
  phase: [1.5707963267948966, 0.0, 1.5707963267948966]
  offset: 0.0
disturbance: !Step {before: 0.5, after: [3.0, 2.0, 1.0], time: 5.0}
controllers:
  smc: {k2: [68.7, 34.9, 12.3]}
  nnsmc: {k1: [45.0, 25.0, 10.0]}
  nnsmac: {k1: [45.0, 25.0, 10.0]}
  afsnc: {k1: [45.0, 25.0, 10.0]}
