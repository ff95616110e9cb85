# Held-out: the paper scenario with seeded Gaussian noise on the fed-back state: 1 mrad on q,
# 0.01 rad/s on v (the sweep's seeds redraw it).
duration: 10.0
faults:
  sensor_noise_std: [0.001, 0.001, 0.01, 0.01]
  seed: 0
