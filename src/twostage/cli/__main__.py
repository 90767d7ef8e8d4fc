"""``python -m twostage.cli``: the ``twostage`` command."""

import sys

from . import main

if __name__ == "__main__":  # importing this module (as the docs tests do) runs nothing
    sys.exit(main())
