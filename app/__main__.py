"""``python -m scalejam_app [serve options]``: start the explorer."""

import sys

from .cli import main

sys.exit(main(["serve", *sys.argv[1:]]))
