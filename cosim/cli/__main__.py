"""``python -m cosim.cli`` is the ``cosim`` command."""

import sys

from . import main

sys.exit(main())
