"""``python -m supervisor`` is the ``deds`` command."""

import sys

from supervisor.cli import entry

sys.exit(entry())
