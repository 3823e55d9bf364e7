import sys

from spall.cli import main

sys.exit(main())
