"""``python -m pinocal.cli``."""

import sys

from pinocal.cli import main

sys.exit(main())
