"""URDF models shipped with tsctl (installed as ``tsctl.robots``)."""
