"""Studies made of many runs: ``compare`` (the paper's table and figures), ``sweep``
(parallel, resumable sweeps), ``tune`` and ``evaluate`` (the fair comparison), and what a
run records for them.

Imports the views, the loop and everything below them.
"""
