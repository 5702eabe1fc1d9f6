"""``python -m cmrobot``: the command line."""

import sys

from cmrobot.cli import main

sys.exit(main())
