"""A real browser for the page tests and the benchmark's screenshots: headless Chromium over WebDriver.

Debian's ``chromium`` and ``chromium-driver`` (``/usr/bin/chromium``, ``/usr/bin/chromedriver``;
``.ci/run`` installs them with apt when missing), driven by Selenium.  Nothing is downloaded at
run time: the driver's path is given, so Selenium Manager is never asked for one.  The flags are
those a closed network needs (no background networking, component updates, sync or QUIC, which
would otherwise try to reach the outside at every start).

``Browser.open(path, offline=True)`` loads a local page with the network emulated off (the
DevTools protocol's ``Network.emulateNetworkConditions``), so anything the page tried to fetch
from elsewhere fails and shows as a console error; ``console_errors()`` returns the browser log's
``SEVERE`` entries (script errors, failed loads), which the tests require to be empty.
"""
from __future__ import annotations

import os
import shutil
import time
from pathlib import Path

CHROMIUM = os.environ.get("MARGINS_CHROMIUM", "/usr/bin/chromium")
CHROMEDRIVER = os.environ.get("MARGINS_CHROMEDRIVER", "/usr/bin/chromedriver")
FLAGS = ("--headless=new", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync",
         "--disable-dev-shm-usage", "--window-size=1280,1000")


def missing() -> str | None:
    """Why no browser can be driven here (None when one can)."""
    try:
        import selenium  # noqa: F401
    except ImportError:
        return "selenium is not installed (pip install '.[dev]')"
    for exe in (CHROMIUM, CHROMEDRIVER):
        if not (Path(exe).is_file() or shutil.which(exe)):
            return f"{exe} not found (apt-get install chromium chromium-driver)"
    return None


class Browser:
    """One headless Chromium session; use as a context manager."""

    def __init__(self, *, width: int = 1280, height: int = 1000):
        from selenium import webdriver
        from selenium.webdriver.chrome.service import Service

        opts = webdriver.ChromeOptions()
        opts.binary_location = CHROMIUM
        for flag in FLAGS:
            opts.add_argument(flag)
        opts.add_argument(f"--window-size={width},{height}")
        opts.set_capability("goog:loggingPrefs", {"browser": "ALL"})
        self.driver = webdriver.Chrome(service=Service(CHROMEDRIVER), options=opts)

    def __enter__(self) -> "Browser":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        self.driver.quit()

    def offline(self, off: bool = True) -> None:
        """Emulate the network off (every request fails) or back on."""
        self.driver.execute_cdp_cmd("Network.enable", {})
        self.driver.execute_cdp_cmd("Network.emulateNetworkConditions",
                                    {"offline": off, "latency": 0, "downloadThroughput": -1,
                                     "uploadThroughput": -1})

    def open(self, path: Path, *, offline: bool = True) -> None:
        """Load the local file ``path`` (the network off unless ``offline`` is False)."""
        self.offline(offline)
        self.driver.get(Path(path).resolve().as_uri())

    def console_errors(self) -> list[str]:
        """The browser log's errors since the last call (script errors, failed loads)."""
        return [e["message"] for e in self.driver.get_log("browser") if e.get("level") == "SEVERE"]

    def text(self, css: str) -> list[str]:
        """The visible text of every element matching ``css``, as the page stands now."""
        from selenium.webdriver.common.by import By

        return [e.text for e in self.driver.find_elements(By.CSS_SELECTOR, css)]

    def images_loaded(self) -> list[bool]:
        """For each ``<img>``: has it loaded and decoded (a broken image has no natural width)?"""
        return self.driver.execute_script(
            "return Array.from(document.images).map(i => i.complete && i.naturalWidth > 0);")

    def wait_for(self, predicate, *, timeout_s: float = 30.0, poll_s: float = 0.2, what: str = "the page"):
        """Poll ``predicate(self)`` until it returns a true value (returned); fail after ``timeout_s``."""
        from selenium.common.exceptions import WebDriverException

        end = time.monotonic() + timeout_s
        while True:
            try:
                got = predicate(self)
            except WebDriverException:  # the page was reloading under us: look again
                got = None
            if got:
                return got
            if time.monotonic() > end:
                raise TimeoutError(f"{what}: not seen within {timeout_s:.0f} s")
            time.sleep(poll_s)

    def screenshot(self, path: Path, *, full_page: bool = True) -> Path:
        """A PNG of the page (its whole height when ``full_page``)."""
        path = Path(path)
        if full_page:
            h = self.driver.execute_script("return Math.max(document.body.scrollHeight, "
                                           "document.documentElement.scrollHeight);")
            w = self.driver.get_window_size()["width"]
            self.driver.set_window_size(w, min(int(h) + 120, 6000))
        path.write_bytes(self.driver.get_screenshot_as_png())
        return path


def keep_screenshot(page: Path, png: Path, *, offline: bool = True) -> str:
    """Open ``page`` in a headless Chromium and keep a full-page screenshot as ``png``; a line for the
    benchmark's table (what was kept, or why not, and any console error seen)."""
    why = missing()
    if why:
        return f"no screenshot of {Path(page).name}: {why}"
    with Browser() as b:
        b.open(page, offline=offline)
        b.screenshot(png)
        errors = b.console_errors()
    return (f"screenshot of {Path(page).name} (network off): `{png.name}`"
            + (f"; console errors: {errors}" if errors else ", no console error"))


__all__ = ["Browser", "missing", "keep_screenshot", "CHROMIUM", "CHROMEDRIVER"]
