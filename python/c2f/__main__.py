"""``python -m c2f ARGS``: the ``c2f`` command line, with Python estimators (``py:module:attr``)."""

import sys

from .bench import main

sys.exit(main())
