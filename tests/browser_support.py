"""Shared by the browser tests: Debian's chromium driven by Playwright (no browser download), a page
helper, and a check that a screenshot shows a drawing."""

import io
import os
import shutil
import socket
import time
from pathlib import Path

import numpy as np
import pytest
from matplotlib.image import imread

CHROMIUM = os.environ.get("HETCOV_CHROMIUM") or shutil.which("chromium") or "/usr/bin/chromium"
ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
        "--disable-component-update", "--disable-sync", "--no-first-run", "--disable-quic"]
VIEWPORT = {"width": 1280, "height": 860}


@pytest.fixture(scope="session")
def browser():
    if not Path(CHROMIUM).is_file():
        pytest.fail(f"the browser tests need Debian's chromium at {CHROMIUM}: apt-get install -y chromium "
                    "(.ci/run does this), or set HETCOV_CHROMIUM to a Chromium binary")
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, args=ARGS)
        yield b
        b.close()


class Page:
    """A page of the viewer; `errors` collects the page's JavaScript errors."""

    def __init__(self, browser, url):
        self.page = browser.new_page(viewport=VIEWPORT)
        self.errors = []
        self.page.on("pageerror", lambda e: self.errors.append(str(e)))
        self.page.goto(url)
        self.page.wait_for_function("window.__hetcov && window.__hetcov.ready", timeout=20000)

    def hook(self):
        return self.page.evaluate("""() => { const h = window.__hetcov;
            return {ready: h.ready, live: h.live, index: h.index, count: h.count, k: h.k, t: h.t,
                    positions: h.positions, H: h.H, Hc: h.Hc, age: h.age, fps: h.fps,
                    status: h.status, lost: h.lost || [], now: Date.now() / 1000}; }""")

    def wait(self, condition, timeout=20000):
        self.page.wait_for_function(f"() => {{ const h = window.__hetcov; return {condition}; }}",
                                    timeout=timeout)

    def text(self, selector):
        return self.page.text_content(selector)

    def close(self):
        assert self.errors == [], self.errors
        self.page.close()


def drawing_check(png):
    """The map canvas shows a drawing: most pixels are not background, many colours, and the
    agents' kind colours are there. Returns the colour count."""
    img = imread(io.BytesIO(png))[..., :3]
    flat = (img.reshape(-1, 3) * 255).round().astype(int)
    colours = len(np.unique(flat[:, 0] * 65536 + flat[:, 1] * 256 + flat[:, 2]))
    assert colours > 50, f"only {colours} colours: a blank canvas?"
    not_white = np.mean(flat.sum(axis=1) < 3 * 250)
    assert not_white > 0.2, f"{not_white:.0%} of the pixels drawn"
    blue = np.all(np.abs(flat - [0x1f, 0x77, 0xb4]) <= 12, axis=1).sum()
    assert blue > 20, f"{blue} pixels of the single integrators' colour"
    return colours


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def wait_for(predicate, timeout, what):
    deadline = time.monotonic() + timeout
    while not predicate():
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out waiting for {what}")
        time.sleep(0.05)
