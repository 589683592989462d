import sys

from xytable.cli import main

sys.exit(main())
