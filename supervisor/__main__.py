"""``python -m supervisor`` is the ``deds`` command."""

import sys

from .cli import main

sys.exit(main())
