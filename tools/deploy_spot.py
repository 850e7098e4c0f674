"""Stream a trained jacta-train policy to Spot, or dry-run it on a MuJoCo twin: the ``jacta-deploy-spot``
command (``jacta_rl.deploy.cli``), runnable from a checkout without installing the console script.

    python tools/deploy_spot.py --checkpoint RUN_DIR                 # dry run on the twin
    python tools/deploy_spot.py --checkpoint RUN_DIR --hostname HOST --execute
"""

import sys

from jacta_rl.deploy.cli import main

if __name__ == "__main__":
    sys.exit(main())
