"""``python -m ssa_marl.cli`` is ``ssa-marl``."""

import sys

from ssa_marl.cli import main

sys.exit(main())
