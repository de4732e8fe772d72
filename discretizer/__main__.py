"""``python -m discretizer``: see discretizer.app.cli."""

import sys

from discretizer.app.cli import main

sys.exit(main())
