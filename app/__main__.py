"""``python -m app`` is the ``kinefit`` command."""

import sys

from app.cli import main

sys.exit(main())
