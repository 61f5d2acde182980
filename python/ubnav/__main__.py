import sys

from ubnav.cli import main

sys.exit(main())
