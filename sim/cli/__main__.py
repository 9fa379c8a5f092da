"""``python -m sim.cli``: the ``vereniki`` command."""

import sys

from . import main

sys.exit(main())
