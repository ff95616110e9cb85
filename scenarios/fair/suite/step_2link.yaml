# Held-out: the paper's reference with a step disturbance on the 2-link arm: 0.5 N m, then
# 3.0 / 2.0 N m from t = 5 s.
duration: 10.0
disturbance: !Step {before: [0.5, 0.5], after: [3.0, 2.0], time: 5.0}
