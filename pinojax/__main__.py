import sys

from pinojax.cli import main

sys.exit(main())
