"""``python -m phongpack``: the same as the ``phongpack`` command."""

import sys

from .cli import main

sys.exit(main())
