# The paper's printed AFSNC gains (r = kappa1/kappa2 = 5/3, phi2 = 3000; THEORY.md section 8 a, b)
# at the paper's printed 5 ms period. AFSNC diverges within a second: the divergence is
# reported (time and joint), and the other three controllers are unaffected.
control_period: 0.005
controllers:
  afsnc: {r: 1.6666666666666667, phi2: 3000.0}
