"""Shared set-up of the suite: NumPy's kernels as every run of the project has them."""

import basekit  # noqa: F401  (first: NumPy's AVX-512 dispatch off before NumPy loads, basekit.numerics)
import pytest
from basekit.numerics import DISABLED_FEATURES, ENV, avx512_dispatch

if avx512_dispatch():  # NumPy was loaded before basekit: the pinned results would not be this project's
    pytest.exit(f"NumPy was imported with its AVX-512 kernels on before basekit could turn them off; run the suite "
                f"with {ENV}='{DISABLED_FEATURES}' (basekit.numerics)", returncode=2)
