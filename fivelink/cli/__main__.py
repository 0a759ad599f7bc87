"""``python -m fivelink.cli``."""

import sys

from . import main

sys.exit(main())
