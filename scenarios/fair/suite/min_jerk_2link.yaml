# Held-out: a point-to-point minimum-jerk move of the 2-link arm, (0, 0) -> (0.6, -0.4) rad
# from t = 0.5 s over 1.5 s, then holding the goal; the paper's disturbance.
duration: 10.0
initial_state: {q: [0.0, 0.0], v: [0.0, 0.0]}
reference: !MinimumJerk {start: [0.0, 0.0], goal: [0.6, -0.4], start_time: 0.5, move_time: 1.5}
