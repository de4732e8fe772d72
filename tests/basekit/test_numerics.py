"""NumPy's AVX-512 kernels stay off, so a seed gives the same floats on every x86-64 CPU (basekit.numerics)."""

import os
import subprocess
import sys

from basekit.numerics import DISABLED_FEATURES, ENV

PROBE = ("import {first}, os, numpy; from basekit.numerics import avx512_dispatch; "
         "print(avx512_dispatch(), os.environ.get('" + ENV + "'))")


def _probe(first: str, **env) -> str:
    clean = {k: v for k, v in os.environ.items() if k != ENV}
    got = subprocess.run([sys.executable, "-c", PROBE.format(first=first)], capture_output=True, text=True,
                         env={**clean, **env}, check=True)
    return got.stdout.strip()


def test_every_package_turns_numpys_avx512_kernels_off_before_numpy_loads():
    for package in ("basekit", "neuromod", "robotsim", "discretizer"):
        assert _probe(package) == f"False {DISABLED_FEATURES}", package


def test_a_users_own_setting_is_kept():
    assert _probe("neuromod", **{ENV: "X86_V4"}) == "False X86_V4"


def test_numpy_imported_first_is_reported_not_changed():
    got = subprocess.run([sys.executable, "-c", "import numpy, os; from basekit.numerics import portable_numpy; "
                          f"print(portable_numpy(), os.environ.get('{ENV}'))"], capture_output=True, text=True,
                         env={k: v for k, v in os.environ.items() if k != ENV}, check=True)
    assert got.stdout.strip() == "False None"


def test_numpy_imported_first_with_its_avx512_kernels_on_is_warned_about():
    got = subprocess.run([sys.executable, "-c", "import numpy; import discretizer; from basekit.numerics import "
                          "avx512_dispatch; print(avx512_dispatch())"], capture_output=True, text=True,
                         env={k: v for k, v in os.environ.items() if k != ENV}, check=True)
    warned = "RuntimeWarning: NumPy was imported before this project with its AVX-512 kernels on" in got.stderr
    assert warned == (got.stdout.strip() == "True")  # a CPU without AVX-512 gives the same floats: no warning
    quiet = subprocess.run([sys.executable, "-c", "import discretizer, numpy"], capture_output=True, text=True,
                           env={k: v for k, v in os.environ.items() if k != ENV}, check=True)
    assert "RuntimeWarning" not in quiet.stderr


def test_numpys_exp_and_log_round_as_the_c_library_does_in_this_suite():
    """With the AVX-512 kernels on, 4606 of these 100 003 exps differ from libm's in the last bit (AMD EPYC)."""
    import math

    import numpy as np

    x = np.linspace(-700.0, 700.0, 100_003)
    assert np.array_equal(np.exp(x), [math.exp(v) for v in x.tolist()])
    y = np.abs(x) + 1e-3
    assert np.array_equal(np.log(y), [math.log(v) for v in y.tolist()])
