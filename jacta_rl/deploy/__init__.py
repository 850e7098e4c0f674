"""Deployment of a trained policy to Spot (``jacta-deploy-spot``): settings and their ranges (settings.py), the
plan from checkpoint and task (deployment.py), the command schedule (schedule.py), the last check of every
outgoing command (guard.py), the twin and state sources (twin.py, objects.py), the bosdyn-client robot
link (spot_link.py), the control loop (loop.py) and the command line (cli.py); testing.py is a fake Spot over
gRPC for the tests and benchmarks.

Nothing here but testing.py imports bosdyn at module level: the dry run needs no ``spot`` extra, ``--execute`` does.
"""
