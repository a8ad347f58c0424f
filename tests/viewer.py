"""A log opened in a real viewer: the Lichtblick web build of ``../shared/lichtblick/web`` in Debian's
headless Chromium, driven by Playwright, the log and its layout served by ``cosim view``'s server.

What the page shows is read from its DOM (panels by their ``data-testid``, their title bars, the Log
panel's text, the playback time) and from screenshots of the panels' canvases (a plot drawn with its
series has coloured pixels; a 3D view that moves changes its pixels). Every wait is on what the page
shows, with a deadline.
"""

from __future__ import annotations

import io
import json
import os
import re
import shutil
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

SHARED = Path(__file__).resolve().parents[2] / "shared"
LICHTBLICK = SHARED / "lichtblick" / "web"
CHROMIUM = Path(os.environ.get("COSIM_CHROMIUM", "/usr/bin/chromium"))
#: software WebGL (SwiftShader) on a machine with no GPU, and none of Chromium's calls home
CHROMIUM_ARGS = [
    "--no-sandbox",
    "--use-gl=angle",
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
    "--ignore-gpu-blocklist",
    "--disable-dev-shm-usage",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
]
#: where the screenshots are kept (a test artefact folder CI can collect)
ARTIFACTS = Path(os.environ.get("COSIM_TEST_ARTIFACTS", Path(__file__).parent.parent / "build" / "test-artifacts"))
#: console messages that are not a fault of the log: Lichtblick's notice that a topic is above 60 Hz
#: (it is a warning, listed here in case a build raises it as an error)
BENIGN = ("High frequency topics detected",)


def missing() -> str | None:
    """Why the viewer tests cannot run here (one line), or None."""
    if not (LICHTBLICK / "index.html").is_file():
        return f"no Lichtblick build at {LICHTBLICK} (../shared is not here)"
    if not CHROMIUM.is_file() and shutil.which("chromium") is None:
        return f"no Chromium at {CHROMIUM} (apt-get install chromium)"
    try:
        import playwright.sync_api  # noqa: F401
    except ImportError:
        return "Playwright is not installed (pip install playwright)"
    return None


def png(data: bytes) -> np.ndarray:
    """A screenshot as an (h, w, 3) uint8 array."""
    from PIL import Image

    return np.asarray(Image.open(io.BytesIO(data)).convert("RGB"))


def coloured(img: np.ndarray) -> float:
    """The fraction of pixels with a clear hue (a series, a model), not white, grey or black."""
    rgb = img.astype(int)
    spread = rgb.max(axis=2) - rgb.min(axis=2)
    return float((spread > 60).mean())


def reddish(img: np.ndarray) -> float:
    """The fraction of pixels where red dominates: the paper UAV's body (URDF colour 0.8 0.2 0.2),
    which the links' green-through-yellow colours of a healthy run never are."""
    r, g, b = (img[..., k].astype(int) for k in range(3))
    return float(((r > 120) & (g < r // 2) & (b < r // 2)).mean())


def grey(img: np.ndarray) -> float:
    """The fraction of grey pixels darker than the light background: an untextured model's (the
    Crazyflie's Collada mesh, lit), not the blue grid or the frames' coloured axes."""
    rgb = img.astype(int)
    return float(((rgb.max(axis=2) < 200) & (rgb.max(axis=2) - rgb.min(axis=2) < 40)).mean())


def settled(shots: Callable[[], dict[str, np.ndarray]], least: float) -> Callable[[], dict[str, float]]:
    """A poll for :meth:`Opened.wait_for`: the coloured fraction of each of ``shots()`` once every one
    is at least ``least`` and each is the same as at the poll before (a loading plot draws a coarse
    preview first); ``{}`` until then."""
    last: dict[str, np.ndarray] = {}

    def poll() -> dict[str, float]:
        now = shots()
        same = last.keys() == now.keys() and all(changed(last[k], now[k]) < 0.0005 for k in now)
        last.clear()
        last.update(now)
        amounts = {k: coloured(img) for k, img in now.items()}
        return amounts if same and min(amounts.values(), default=least) >= least else {}

    return poll


def changed(a: np.ndarray, b: np.ndarray) -> float:
    """The fraction of pixels that differ between two screenshots of one element."""
    if a.shape != b.shape:
        return 1.0
    return float((np.abs(a.astype(int) - b.astype(int)).max(axis=2) > 24).mean())


def seconds(text: str) -> float:
    """The playback clock's ``... 12:00:20.099 AM ...`` (time of day from the epoch) as seconds."""
    m = re.search(r"(\d+):(\d\d):(\d\d(?:\.\d+)?)", text)
    if m is None:
        raise ValueError(f"no time in the playback clock {text!r}")
    return (int(m.group(1)) % 12) * 3600 + int(m.group(2)) * 60 + float(m.group(3))


@dataclass
class Opened:
    """One page of the viewer with one data source and layout."""

    page: object
    layout: dict
    name: str
    problems: list[str] = field(default_factory=list)

    # --- what the page shows ---------------------------------------------------------------------
    def panel(self, pid: str):
        return self.page.locator(f'[data-testid="panel-mouseenter-container {pid}"]')  # type: ignore[attr-defined]

    def title(self, pid: str) -> str:
        return self.panel(pid).locator('[data-testid="mosaic-drag-handle"]').first.inner_text().strip()

    def canvas(self, pid: str) -> np.ndarray:
        return png(self.panel(pid).locator("canvas").first.screenshot(timeout=120_000))

    def canvases(self, pids: list[str]) -> dict[str, np.ndarray]:
        """Each panel's canvas, cut from one screenshot of the page (one element screenshot each
        waits for the page to be still, which a page loading a log seldom is)."""
        boxes = {pid: self.panel(pid).locator("canvas").first.bounding_box() for pid in pids}
        page = png(self.page.screenshot(timeout=120_000))  # type: ignore[attr-defined]
        return {pid: page[int(b["y"]) : int(b["y"] + b["height"]), int(b["x"]) : int(b["x"] + b["width"])]
                for pid, b in boxes.items()}  # fmt: skip

    def log_text(self) -> str:
        return self.page.locator('[data-testid="log-panel-root"]').first.inner_text()  # type: ignore[attr-defined]

    def clock(self) -> float:
        field = self.page.locator('[data-testid="PlaybackTime-text"] input').first  # type: ignore[attr-defined]
        return seconds(field.input_value())

    def live_clock(self) -> float:
        """A live source's clock: the app bar's ``ws://HOST:PORT NAME / 43.51``."""
        text = self.page.locator("body").inner_text()  # type: ignore[attr-defined]
        m = re.search(r"ws://\S+.*?/\s*(\d+\.\d+)", text, re.S)
        if m is None:
            raise ValueError("no live clock in the app bar")
        return float(m.group(1))

    def legend(self, pid: str) -> list[str]:
        return [
            s.strip() for s in self.panel(pid).locator('[data-testid="plot-legend-row-path-label"]').all_inner_texts()
        ]

    def shot(self, tag: str) -> Path:
        ARTIFACTS.mkdir(parents=True, exist_ok=True)
        out = ARTIFACTS / f"viewer-{self.name}-{tag}.png"
        self.page.screenshot(path=str(out), timeout=120_000)  # type: ignore[attr-defined]
        return out

    # --- waits -------------------------------------------------------------------------------------
    def wait_for(self, what: str, ok, timeout: float = 150.0, every: float = 2.0):
        """Poll ``ok()`` until it returns something true; AssertionError naming ``what`` at the deadline."""
        deadline = time.monotonic() + timeout
        last: object = None
        while True:
            try:
                last = ok()
            except Exception as exc:  # an element not there yet
                last = exc
            if last and not isinstance(last, Exception):
                return last
            if time.monotonic() > deadline:
                self.shot(f"timeout-{re.sub(r'[^a-z0-9]+', '-', what.lower())[:40]}")
                raise AssertionError(f"{self.name}: {what} not seen within {timeout:g} s (last: {last!r})")
            time.sleep(every)

    def seek(self, fraction: float) -> float:
        """Click the playback bar at ``fraction`` of its length; the clock it then shows [s]."""
        bar = self.page.locator('[data-testid="playback-slider"]').first  # type: ignore[attr-defined]
        box = bar.bounding_box()
        bar.click(position={"x": max(1.0, min(box["width"] - 1, fraction * box["width"])), "y": box["height"] / 2})
        before = None

        def settled():
            nonlocal before
            now = self.clock()
            same, before = now == before, now
            return same

        self.wait_for("the clock after a seek", settled, timeout=30, every=1.0)
        self.page.mouse.move(0, 0)  # type: ignore[attr-defined]  # no hover tooltip over the panels
        return self.clock()


class Viewer:
    """One Chromium for every test, serving Lichtblick; :meth:`open` a log (or a live source) in a page."""

    def __init__(self):
        from playwright.sync_api import sync_playwright

        from cosim.platoon.review.serve import Served

        self._pw = sync_playwright().start()
        exe = CHROMIUM if CHROMIUM.is_file() else Path(shutil.which("chromium") or CHROMIUM)
        self.browser = self._pw.chromium.launch(executable_path=str(exe), args=CHROMIUM_ARGS)
        self.served = Served()
        self.app = self.served.folder(LICHTBLICK)

    def open(self, name: str, source: dict[str, str], layout: Path, size: tuple[int, int] = (1280, 800)) -> Opened:
        """A page of ``size`` (width, height) on the data source ``source`` (``ds`` and its parameters)
        with the layout file."""
        from urllib.parse import quote, urlencode

        data = self.served.files({layout.name: layout})
        query = {**source, "layoutUrl": f"{data}/{layout.name}"}
        page = self.browser.new_page(viewport={"width": size[0], "height": size[1]})
        opened = Opened(page, json.loads(layout.read_text()), name)
        page.on("console", lambda m: _problem(opened, m.type, m.text))
        page.on("pageerror", lambda e: opened.problems.append(f"page error: {e}"))
        page.goto(f"{self.app}/?{urlencode(query, quote_via=quote, safe=':/')}")
        return opened

    def open_log(self, name: str, log: Path, layout: Path) -> Opened:
        data = self.served.files({log.name: log})
        return self.open(name, {"ds": "remote-file", "ds.url": f"{data}/{log.name}"}, layout)

    def close(self) -> None:
        self.browser.close()
        self._pw.stop()
        self.served.close()


def _problem(opened: Opened, kind: str, text: str) -> None:
    if kind == "error" and not any(b in text for b in BENIGN):
        opened.problems.append(f"console error: {text[:300]}")
