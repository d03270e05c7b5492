import sys

from aria.cli import main

sys.exit(main())
