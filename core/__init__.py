"""icedock: a behavior-tree mission executive for autonomous underwater docking."""

import os

__version__ = "0.1.0"

# One BLAS thread unless the user says otherwise: icedock's matrices are at most ~60 × 60, where
# OpenBLAS's threads only cost.  A replay of a 440 s under-ice log took 105 s with two threads
# and 47 s with one, on a 2-core machine with other jobs on it.  Set before numpy is imported.
for _variable in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_variable, "1")
