"""``python -m fcu_sim``: the same as the ``fcu-sim`` console script."""

import sys

from fcu_sim.process import main

sys.exit(main())
