"""The `georig` command line: argparse front ends over `core` (and `app` for `georig gui`)."""
from core.threads import blas_single_threaded

blas_single_threaded()  # before anything imports numpy
