# The paper scenario with the adaptive gain xi actually adapting (THEORY.md section 4):
# xi_(k+1) = clip(xi_k + T (gamma_xi ||s||^2 - sigma_xi (xi_k - xi0)), 0, xi_max).
# Only NNSMAC and AFSNC use xi.
controllers:
  nnsmac: {gamma_xi: 200.0, sigma_xi: 0.5, xi_max: 100.0}
  afsnc: {gamma_xi: 200.0, sigma_xi: 0.5, xi_max: 100.0}
