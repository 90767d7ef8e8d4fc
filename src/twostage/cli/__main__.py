"""``python -m twostage.cli``: the ``twostage`` command."""

import sys

from . import main

sys.exit(main())
