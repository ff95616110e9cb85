"""The real-robot path: the iiwa LCM interface, the start-up gate and the watchdog, the
controller and simulated-robot nodes, and the ``drive`` and ``sim-robot`` programs.

Imports the loop and everything below it; no study or view imports it.
"""
