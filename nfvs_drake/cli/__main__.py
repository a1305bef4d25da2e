"""``python -m nfvs_drake.cli`` = ``nfvs-drake``."""

import sys

from .main import main

sys.exit(main())
