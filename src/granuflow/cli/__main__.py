import sys

from granuflow.cli import main

sys.exit(main())
