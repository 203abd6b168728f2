"""Meshcat playback of runs: live at real time, or as one self-contained HTML file.

Needs the ``viewer`` extra (``pip install 'tsctl[viewer]'``) to show anything, but
imports without it: Meshcat is imported only when a scene is built. The modules:

- :mod:`~tsctl.viewer.playback`: the entry points on results and on run folders;
- :mod:`~tsctl.viewer.geometry`: the robot's visual parts (meshes or simple shapes);
- :mod:`~tsctl.viewer.objects`: the Meshcat objects of those parts and of the traces;
- :mod:`~tsctl.viewer.scene`: the scene of one or several runs, frame by frame;
- :mod:`~tsctl.viewer.html`: the self-contained HTML animation;
- :mod:`~tsctl.viewer.browser`: the check of a written animation in headless Chromium.

This package only re-exports the entry points.
"""

from .browser import check_page, find_browser
from .playback import (
    CONTROLLER_ORDER,
    check_html_target,
    load_run,
    play,
    play_run,
    write_html,
    write_run_html,
)

__all__ = [
    "CONTROLLER_ORDER",
    "check_html_target",
    "check_page",
    "find_browser",
    "load_run",
    "play",
    "play_run",
    "write_html",
    "write_run_html",
]
