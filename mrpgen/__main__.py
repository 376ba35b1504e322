"""``python -m mrpgen``: the command line (as the ``mrpgen`` script)."""

import sys

from .cli import main

sys.exit(main())
