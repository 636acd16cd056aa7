"""``python -m tripend_pin.cli``: the ``tripend`` command."""

import sys

from . import main

if __name__ == "__main__":
    sys.exit(main())
