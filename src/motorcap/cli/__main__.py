"""``python -m motorcap.cli``: the same as the ``motorcap`` command."""

from motorcap.cli.run import console_main

console_main()
