"""``python -m weaverbots.cli``: the same command line as the ``weaverbots`` script."""

from . import main

main()
