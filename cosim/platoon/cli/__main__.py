"""``python -m cosim.platoon.cli``."""

import sys

from . import main

sys.exit(main())
