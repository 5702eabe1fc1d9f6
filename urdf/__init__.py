"""Xacro model files of the CM robot and their default parameter file (data only).

Installed as ``cmrobot.urdf``; read with :func:`importlib.resources.files`."""
