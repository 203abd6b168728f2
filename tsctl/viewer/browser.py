"""Checking a written HTML animation in a real browser (headless Chromium), when one exists.

The page marks itself ``<body data-tsctl="ready">`` once its scene has loaded without a
script error, or ``data-tsctl="error"`` with the messages in ``<pre id="tsctl-errors">``
(:mod:`tsctl.viewer.html`). :func:`check_page` loads the file headless, reads that mark
from the DOM and raises :class:`~tsctl.ViewerError` for a page that cannot render, so
``tsctl play --html`` never reports success for one. Without a browser the page is not
checked, and the caller says so.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import tempfile
from pathlib import Path

from ..exceptions import ViewerError

ENV = "TSCTL_BROWSER"  # a browser binary to use instead of the first found on PATH
CANDIDATES = ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable")
VIRTUAL_TIME = 15000  # [ms] of page time the browser runs before the DOM is read
TIMEOUT = 180.0  # [s] wall-clock limit of one browser run
FLAGS = ("--headless", "--no-sandbox", "--disable-gpu", "--enable-unsafe-swiftshader",
         "--no-first-run", "--disable-background-networking", "--disable-component-update",
         "--disable-sync", "--hide-scrollbars")
_STATUS = re.compile(r'<body[^>]*data-tsctl="(\w+)"')
_ERRORS = re.compile(r'<pre id="tsctl-errors"[^>]*>(.*?)</pre>', re.S)


def find_browser() -> str | None:
    """Path of a Chromium-like browser: ``$TSCTL_BROWSER``, else the first on PATH."""
    names = (os.environ[ENV],) if os.environ.get(ENV) else CANDIDATES
    for name in names:
        path = shutil.which(name)
        if path:
            return path
    return None


def page_status(html: Path, browser: str, window: tuple[int, int] = (800, 600)
                ) -> tuple[str, str]:
    """``("ready" | "error" | "", error text)`` of ``html`` after it has loaded in ``browser``.

    ``""``: the page never marked itself (its script did not run to the end).
    """
    with tempfile.TemporaryDirectory(prefix="tsctl-browser-") as profile:
        cmd = [browser, *FLAGS, f"--user-data-dir={profile}",
               f"--window-size={window[0]},{window[1]}",
               f"--virtual-time-budget={VIRTUAL_TIME}", "--dump-dom",
               Path(html).resolve().as_uri()]
        try:
            dom = subprocess.run(cmd, capture_output=True, text=True, timeout=TIMEOUT,
                                 check=False).stdout
        except (OSError, subprocess.TimeoutExpired) as error:
            raise ViewerError(f"could not check {html} in {browser}: {error}") from None
    status, errors = _STATUS.search(dom), _ERRORS.search(dom)
    return (status[1] if status else ""), (errors[1].strip() if errors else "")


def check_page(html: Path, browser: str | None = None) -> str | None:
    """Load ``html`` headless and raise :class:`~tsctl.ViewerError` unless it rendered.

    Returns the browser used, or ``None`` when no browser was found (not checked).
    """
    browser = browser or find_browser()
    if browser is None:
        return None
    status, errors = page_status(html, browser)
    if status == "ready":
        return browser
    first = errors.splitlines()[0] if errors else "the page never finished loading"
    raise ViewerError(f"the HTML animation {html} does not render in {Path(browser).name}: "
                      f"{first} (the file is kept for inspection)")
