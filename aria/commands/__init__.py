"""Sub-commands of the ``aria`` program (see :mod:`aria.cli`)."""
