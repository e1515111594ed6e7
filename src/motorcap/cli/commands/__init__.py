"""The handlers of the ``motorcap`` commands, by topic; each only reads its options, calls the
library and prints (:mod:`motorcap.cli.run` imports a module when one of its commands runs)."""
