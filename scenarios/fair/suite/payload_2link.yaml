# Held-out: the paper scenario with a payload picked up mid-run: the tip mass m2 goes from
# 1 to 2 kg at t = 5 s (the controllers are not told).
duration: 10.0
plant:
  payload_change: {time: 5.0, masses: [1.0, 2.0]}
