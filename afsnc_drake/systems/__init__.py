"""The Drake systems: the controller LeafSystems, the reference and disturbance sources,
the actuator and sensor faults, the delay compensator and the divergence monitor.

Imports the model, the config and the math below it.
"""
