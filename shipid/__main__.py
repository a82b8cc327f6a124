"""``python -m shipid``: the ``shipid`` command, for an environment whose scripts folder is not
on ``PATH``."""
import sys

from shipid.cli import main

if __name__ == "__main__":
    sys.exit(main())
