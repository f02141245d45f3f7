"""`python -m ggins` is the `ggins` command."""
import sys

from .cli import main

sys.exit(main())
