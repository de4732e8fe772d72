"""The project's version, read from the installed package's metadata (pyproject.toml is its one source)."""

from importlib.metadata import PackageNotFoundError, version

DISTRIBUTION = "neuromod"  # the one distribution that installs basekit, neuromod, robotsim and discretizer

try:
    __version__ = version(DISTRIBUTION)
except PackageNotFoundError:  # run from a checkout that was never installed
    __version__ = "0+unknown"
