# Training (tune) scenario, 2-link arm: a sinusoid unlike the paper's and the suite's
# (different amplitudes, frequencies, phases and offsets), the paper's disturbance.
duration: 4.0
initial_state: {q: [0.12, 0.0], v: [0.0, 0.0]}
reference:
  amplitude: [0.15, 0.08]
  frequency: [0.8, 0.6]
  phase: [1.0, 0.3]
  offset: [0.05, -0.05]
