"""``python -m armtable``: the ``armtable`` command."""

import sys

from armtable.cli import main

sys.exit(main())
