"""``python -m supervisor`` is the ``deds`` command."""

import sys

from supervisor.cli import main

sys.exit(main())
