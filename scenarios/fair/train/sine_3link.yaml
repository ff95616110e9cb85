# Training (tune) scenario, 3-link arm (models/three_link_arm.urdf, docs/ARMS.md): a sinusoid
# unlike scenarios/three_link.yaml's, its disturbance, its hand-set gains.
duration: 4.0
plant: {model: models/three_link_arm.urdf, gravity: 9.8}
initial_state: {q: [0.12, -0.05, 0.1], v: 0.0}
reference:
  amplitude: [0.12, 0.1, 0.08]
  frequency: [0.7, 0.6, 0.8]
  phase: [1.2, 0.4, 2.0]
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
