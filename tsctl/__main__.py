"""``python -m tsctl``: the command line of :mod:`tsctl.cli`."""

import sys

from .cli import main

sys.exit(main())
