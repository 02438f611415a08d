import sys

from slipest.cli import main

sys.exit(main())
