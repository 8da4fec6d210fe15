"""``python -m ssa_marl`` is ``ssa-marl``."""

import sys

from ssa_marl.cli import main

sys.exit(main())
