import sys

from hpts.cli import main

sys.exit(main())
