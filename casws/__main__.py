"""``python -m casws COMMAND ...``: the console command ``casws`` (:mod:`casws.cli`)."""

import sys

from .cli import main

sys.exit(main())
