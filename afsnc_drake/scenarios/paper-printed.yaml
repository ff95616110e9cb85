# The paper's gains as printed (THEORY.md section 8 a, b): r = kappa1/kappa2 = 5/3 and
# phi2 = 3000 for AFSNC. They need a short period: T = 0.5 ms. At the paper's 5 ms this
# controller diverges within a second (set control_period: 0.005 to see it caught).
control_period: 0.0005
controllers:
  afsnc: {r: 1.6666666666666667, phi2: 3000.0}
