# Held-out: the paper scenario with joint friction F = Fv v + Fc sgn(v) (eq. 1): viscous
# 0.5 N m s/rad and Coulomb 0.3 N m per joint.
duration: 5.0
plant:
  viscous_friction: [0.5, 0.5]
  coulomb_friction: [0.3, 0.3]
