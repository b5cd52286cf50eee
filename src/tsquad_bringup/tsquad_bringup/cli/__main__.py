"""``python -m tsquad_bringup.cli``: the tsquad command."""
import sys

from . import main

sys.exit(main())
