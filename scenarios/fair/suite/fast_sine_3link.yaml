# Held-out: a faster, larger sinusoid on the 3-link arm (0.15 rad at 1.5 / 2.0 / 1.5 rad/s).
duration: 10.0
plant: {model: models/three_link_arm.urdf, gravity: 9.8}
initial_state: {q: [0.14, -0.01, 0.14], v: 0.0}
reference:
  amplitude: 0.15
  frequency: [1.5, 2.0, 1.5]
  phase: [1.5707963267948966, 0.0, 1.5707963267948966]
  offset: 0.0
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
