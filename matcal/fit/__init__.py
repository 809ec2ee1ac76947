"""Fitting: named bounded least squares, results with uncertainty budgets.

``matcal.fit.result`` holds the shared result types; ``matcal.fit.trace``
analyses decay traces (period, damping ratio, backbone);
``matcal.fit.damping`` maps modal damping to material damping;
``matcal.fit.modulus`` fits E to sag shapes. Importing this package loads
only the result types (no solid model, no plotting).
"""
from .result import BudgetTerm, FitResult, Identifiability, Parameter, least_squares_fit

__all__ = ["Parameter", "FitResult", "BudgetTerm", "Identifiability", "least_squares_fit"]
