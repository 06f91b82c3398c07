"""``python -m cvpst_gym.cli``: the ``cvpst`` command without its console script."""

import sys

from cvpst_gym.cli import main

sys.exit(main())
