"""The bridge between the physical robot and the paper's 10x10 grid agent."""

from basekit.interrupt import stop_early

stop_early("discretizer")  # a signal while the command line imports is one line, not a traceback
