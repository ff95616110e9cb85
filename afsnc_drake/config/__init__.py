"""The configuration: the typed scenario dataclasses and the other file kinds, the
controller parameters and their layout, and the checks of single values.

Imports only :mod:`afsnc_drake.core` and :mod:`afsnc_drake.errors` (and pydrake's YAML
loader).
"""
