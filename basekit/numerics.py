"""Floating-point results that do not depend on which x86-64 CPU runs them.

NumPy chooses its SIMD kernels when it is imported, the widest the CPU offers. Its AVX-512 kernels for
float64 ``exp``, ``log`` and the other transcendental functions round differently in the last bit from
the AVX2 and scalar ones, and this project's runs amplify such bits: the GRN's protein dynamics and the
localiser's likelihoods turn one different bit into a different run. Measured on an AVX-512 machine (AMD
EPYC, family 25 model 17) against pins taken on one without it: ``table2 --quick``'s GRN rows, the
pinned sweep and ablation, four pinned localisation tracks and a kidnap trial's recoveries all differed;
with NumPy's AVX-512 dispatch off, every one matched bit for bit.

So importing ``basekit`` (which every package of this project does first) turns NumPy's AVX-512 dispatch
off through ``NPY_DISABLE_CPU_FEATURES``, unless NumPy is already imported or the variable is set; NumPy
already imported with its AVX-512 kernels on gives a ``RuntimeWarning`` that says so. The
names cover NumPy 1.26 to 2.4 (NumPy ignores names it does not dispatch to). Child processes (the worker
pools) inherit the variable; a Dask worker started by hand should be started with it set
(docs/ARCHITECTURE.md, "Same seed, same result").
"""

from __future__ import annotations

import os
import sys

DISABLED_FEATURES = "X86_V4 AVX512_SKX AVX512_CLX AVX512_CNL AVX512_ICL AVX512_SPR AVX512F"
"""NumPy's AVX-512 dispatch targets (2.x groups them as X86_V4; 1.26 names each generation)."""
DISPATCH_TARGETS = ("X86_V4", "AVX512_SKX")
"""The lowest AVX-512 target NumPy dispatches to (2.x, 1.26): off when any AVX-512 kernel is off."""
ENV = "NPY_DISABLE_CPU_FEATURES"


def portable_numpy() -> bool:
    """Turn NumPy's AVX-512 dispatch off before NumPy loads; False when it is too late (NumPy imported)."""
    if "numpy" in sys.modules:
        return os.environ.get(ENV) is not None
    os.environ.setdefault(ENV, DISABLED_FEATURES)
    return True


def avx512_dispatch() -> bool:
    """Whether the imported NumPy runs AVX-512 kernels (True only on a CPU that has them, with them enabled)."""
    import numpy as np

    try:
        from numpy._core._multiarray_umath import __cpu_features__ as features
    except ImportError:  # NumPy 1.26
        from numpy.core._multiarray_umath import __cpu_features__ as features
    del np
    return any(features.get(name, False) for name in DISPATCH_TARGETS)


def warn_if_not_portable() -> None:
    """A warning when NumPy, imported before this project, runs its AVX-512 kernels: this process's runs then
    differ from the command line's for the same seed."""
    if avx512_dispatch():
        import warnings

        warnings.warn(f"NumPy was imported before this project with its AVX-512 kernels on, so runs in this process "
                      f"will not match the command line's for the same seed; import the project first or set "
                      f"{ENV}='{DISABLED_FEATURES}' (basekit.numerics)", RuntimeWarning, stacklevel=3)
