"""The names of the built-in scenarios (no imports: the command line's ``--help`` lists
them without loading numpy or pydrake)."""

#: Built-in scenario names, each a YAML file shipped in ``afsnc_drake/scenarios``.
PRESETS = ("paper", "paper-printed", "robust")
