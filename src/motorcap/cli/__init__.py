"""The ``motorcap`` command line.

:mod:`.options` builds the parser (shared option groups whose converters parse every value);
:mod:`.run` runs a command and turns every failure into one line and exit status 2; each
command's handler lives in :mod:`.commands`, imported only when that command runs, so
``motorcap --help`` never loads the numerical code.
"""

from motorcap.cli.run import console_main, main

__all__ = ["console_main", "main"]
