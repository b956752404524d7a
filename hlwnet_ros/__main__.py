"""``python -m hlwnet_ros``: the same as the ``hlwnet`` command."""

import sys

from hlwnet_ros.cli.main import main

if __name__ == '__main__':
    sys.exit(main())
