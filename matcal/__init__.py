"""matcal: calibrate soft-solid material parameters from video and use them in FSI.

Measure (``matcal.video``) -> model (``matcal.solid``) -> fit (``matcal.fit``)
-> diagnose (``matcal.diagnose``) -> record/report -> simulate (``matcal.fsi``).
"""
__version__ = "0.1.0"

from .errors import MatcalError

__all__ = ["__version__", "MatcalError"]
