"""The base layer under the three packages: what ``neuromod``, ``robotsim`` and ``discretizer`` share.

It owns the concepts more than one package needs (the cells of a coverage grid and
their moves, the one input-error type, the command-line kit, atomic writes, safe
readers for user files) and imports nothing from the packages above it.
"""

from basekit.numerics import portable_numpy, warn_if_not_portable

if not portable_numpy():  # before NumPy loads: the same floats on every x86-64 CPU (basekit.numerics)
    warn_if_not_portable()
