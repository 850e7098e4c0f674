"""How a deployment refuses or stops: one line naming the cause."""


class DeployError(RuntimeError):
    """The tool refuses to start (bad setting, checkpoint, task or robot) or the robot refused a step before
    the control loop began: exit code 2 on the command line."""


class Stop(Exception):
    """The watchdog stops the control loop; the message says why (the robot is then brought to a safe state)."""


class UnsafeCommand(Stop):
    """An outgoing command failed its last check and was not sent; the message names the joint and the check."""
