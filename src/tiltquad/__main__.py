"""``python -m tiltquad`` is the ``tiltquad`` command."""

import sys

from .cli import main

sys.exit(main())
