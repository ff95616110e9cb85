import sys

from afsnc_drake.cli.app import main

sys.exit(main())
