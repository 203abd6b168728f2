"""URDF models and sidecars shipped with tsctl (installed as ``tsctl.robot.shipped``)."""
