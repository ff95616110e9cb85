"""Output files written atomically (a failed run leaves nothing half-written), and the
readers of logs and journals.

Imports only :mod:`afsnc_drake.errors`.
"""
