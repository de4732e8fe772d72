"""``python -m discretizer``: see discretizer.cli."""

import sys

from discretizer.cli import main

sys.exit(main())
