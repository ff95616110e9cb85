# Held-out: scenarios/three_link.yaml with one sample (5 ms) of actuation delay.
duration: 5.0
plant: {model: models/three_link_arm.urdf, gravity: 9.8}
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
faults:
  actuation_delay: 1
controllers:
  smc: {k2: [68.7, 34.9, 12.3]}
  nnsmc: {k1: [45.0, 25.0, 10.0]}
  nnsmac: {k1: [45.0, 25.0, 10.0]}
  afsnc: {k1: [45.0, 25.0, 10.0]}
