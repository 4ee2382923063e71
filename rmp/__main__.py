"""``python -m rmp``, the same as the ``rmp`` console script."""

from rmp.cli import main

main()
