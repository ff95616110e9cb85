# The paper's simulation (THEORY.md section 5): the appendix arm, qd1 = 0.1 cos 0.5t,
# qd2 = 0.1 sin 0.5t, the sinusoidal disturbance, q(0) = (0.09, -0.09), 20 s, T = 5 ms.
# Every field has this value by default; the file spells them out as a template.
duration: 20.0
control_period: 0.005
plant:
  model: models/two_link_arm.urdf
  gravity: 9.8
  viscous_friction: [0.0, 0.0]
  coulomb_friction: [0.0, 0.0]
initial_state: {q: [0.09, -0.09], v: [0.0, 0.0]}
reference:
  amplitude: [0.1, 0.1]
  frequency: [0.5, 0.5]
  phase: [1.5707963267948966, 0.0]
  offset: [0.0, 0.0]
disturbance: !Sinusoidal
  offset: [0.5, 0.5]
  amplitude: [0.4, 0.4]
  frequency: [1.0, 1.0]
  phase: [0.0, 1.5707963267948966]
