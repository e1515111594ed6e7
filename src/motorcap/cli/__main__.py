"""``python -m motorcap.cli``: the same as the ``motorcap`` command."""

import sys

from motorcap.cli.run import main

sys.exit(main())
