"""The model of the arm: the MultibodyPlant from URDF, the resolve pass of a scenario
against that model, batch Newton-Euler, the true f(x) of eq. (15), inertia-scaled gains and
the generator of point-mass arms.

Imports the config and the math below it.
"""
