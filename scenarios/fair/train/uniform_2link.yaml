# Training (tune) scenario, 2-link arm: the paper's reference with a random disturbance,
# uniform in [0, 1) N m, redrawn every 5 ms (the sweep's seeds redraw it).
duration: 4.0
initial_state: {q: [0.05, -0.12], v: [0.0, 0.0]}
disturbance: !Uniform {low: [0.0, 0.0], high: [1.0, 1.0], period: 0.005, seed: 3}
