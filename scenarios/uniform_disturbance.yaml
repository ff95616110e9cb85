# The paper scenario with the disturbance drawn uniformly in [0, 1) N m per joint, redrawn
# every control period (THEORY.md section 3), instead of the default sinusoid.
disturbance: !Uniform {low: [0.0, 0.0], high: [1.0, 1.0], period: 0.005, seed: 0}
