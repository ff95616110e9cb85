# Held-out: a faster, larger sinusoid on the 2-link arm (0.2 / 0.15 rad at 1.5 / 2.0 rad/s,
# against the paper's 0.1 rad at 0.5 rad/s).
duration: 10.0
initial_state: {q: [0.18, -0.02], v: [0.0, 0.0]}
reference:
  amplitude: [0.2, 0.15]
  frequency: [1.5, 2.0]
  phase: [1.5707963267948966, 0.0]
  offset: [0.0, 0.0]
