"""``python -m armtable.cli``: the ``armtable`` command."""

import sys

from armtable.cli import main

sys.exit(main())
