"""The parts of tools/deploy_spot.py: deployment plan, command schedule, state sources (twin, motion
capture) and the bosdyn-client robot link."""
