# The paper's printed x(0) = [0.9, 0.4, 0.5, 3.0, 0.5, 0] read as [q1, q1dot, q2, q2dot]
# (its first four entries, in the state order of the cited baseline code; THEORY.md section 8 f):
# q(0) = (0.9, 0.5) rad, v(0) = (0.4, 3.0) rad/s. A large initial error.
initial_state: {q: [0.9, 0.5], v: [0.4, 3.0]}
