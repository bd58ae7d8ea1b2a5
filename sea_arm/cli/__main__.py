"""``python -m sea_arm.cli``."""

import sys

from . import main

sys.exit(main())
