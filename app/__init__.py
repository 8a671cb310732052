"""Georig's desktop app: a PySide6 / pyqtgraph shell over `core`. Qt lives here and only here."""
from core.threads import blas_single_threaded

blas_single_threaded()  # before anything imports numpy
