"""``python -m robotsim``: see robotsim.cli."""

import sys

from robotsim.cli import main

sys.exit(main())
