"""The closed loop: assembling arm, controller and sources into a Diagram, running it,
and the result of a run (``simulate``).

Imports the systems and everything below them.
"""
