"""The math of the controllers, in plain numpy functions: sliding surfaces, the RBF
network, the control laws, one control sample (the numpy step), the compiled step's
loader, the metrics and the statistics.

Importable without pydrake: nothing here imports Drake (the AutoDiffXd scalar type is
handled by duck typing, THEORY.md section 12). Imports only :mod:`afsnc_drake.errors`.
"""
