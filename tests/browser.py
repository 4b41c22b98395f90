"""Render a page in headless Chromium: its DOM after loading, and a screenshot.

Uses the browser's own ``--dump-dom`` and ``--screenshot`` (no driver library): every call
starts a fresh browser with a fresh profile directory, loads the file, and exits. Debian's
``chromium`` package (``apt-get install -y chromium``) provides ``/usr/bin/chromium``; the
flags below let it run as root in a container without a display, a GPU, a D-Bus or a network.

The DOM is returned as text and can be parsed with :func:`parse`, a small tree builder on the
standard library's HTML parser, enough to find elements and read their text and attributes.
"""

from __future__ import annotations

import shutil
import subprocess
import tempfile
from dataclasses import dataclass, field
from html.parser import HTMLParser
from pathlib import Path

import numpy as np

#: where to look for the browser, in order
CANDIDATES = ("chromium", "/usr/bin/chromium", "chromium-browser", "google-chrome")
#: seconds a single browser run may take (a cold start in a container takes 1 to 3 s)
TIMEOUT_S = 90

FLAGS = (
    "--headless",
    "--no-sandbox",  # running as root: the sandbox refuses to start
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--disable-extensions",
    "--disable-dev-shm-usage",  # small /dev/shm in containers
    "--hide-scrollbars",
    "--force-device-scale-factor=1",
    "--virtual-time-budget=10000",  # let layout and painting finish before the dump
)


class BrowserMissing(RuntimeError):
    """No Chromium found."""


def find_chromium() -> str:
    """Path of the Chromium executable, or :class:`BrowserMissing` saying how to install it."""
    for name in CANDIDATES:
        path = shutil.which(name)
        if path:
            return path
    raise BrowserMissing(
        "headless Chromium is needed to check the HTML report but none was found (looked for "
        + ", ".join(CANDIDATES) + "); install it with `apt-get install -y chromium` "
        "(.ci/run does this before the tests)")


def _run(args: list[str], url: str, window: tuple[int, int]) -> subprocess.CompletedProcess:
    exe = find_chromium()
    with tempfile.TemporaryDirectory(prefix="zrp-chromium-") as profile:
        cmd = [exe, *FLAGS, f"--user-data-dir={profile}",
               f"--window-size={window[0]},{window[1]}", *args, url]
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=TIMEOUT_S,
                              cwd=profile)
    if proc.returncode != 0:
        raise RuntimeError(f"chromium exited with {proc.returncode}:\n{proc.stderr[-4000:]}")
    return proc


def _url(path: str | Path) -> str:
    return Path(path).resolve().as_uri()


def dump_dom(path: str | Path, window: tuple[int, int] = (1280, 1000)) -> str:
    """The page's DOM after loading, serialised as HTML by the browser."""
    proc = _run(["--dump-dom"], _url(path), window)
    if "<html" not in proc.stdout:
        raise RuntimeError(f"chromium returned no DOM for {path}:\n{proc.stderr[-4000:]}")
    return proc.stdout


def screenshot(path: str | Path, png: str | Path,
               window: tuple[int, int] = (1280, 1000)) -> np.ndarray:
    """Screenshot of the page's first ``window`` pixels, saved to ``png``.

    Returns:
        The image as floats in [0, 1], shape (height, width, 3).
    """
    from matplotlib import image

    png = Path(png).resolve()
    png.unlink(missing_ok=True)
    _run([f"--screenshot={png}"], _url(path), window)
    if not png.exists():
        raise RuntimeError(f"chromium wrote no screenshot {png}")
    pixels = image.imread(png)
    if pixels.dtype != np.float32 and pixels.dtype != np.float64:
        pixels = pixels / 255.0
    return np.asarray(pixels[..., :3], dtype=float)


# -- a small DOM ----------------------------------------------------------------------------------

_VOID = {"area", "base", "br", "col", "embed", "hr", "img", "input", "link", "meta", "source",
         "track", "wbr"}


@dataclass
class Element:
    """An element of a parsed page: tag, attributes, children (elements and text)."""

    tag: str
    attrs: dict[str, str] = field(default_factory=dict)
    children: list = field(default_factory=list)

    def iter(self):
        """This element and every element below it, in document order."""
        yield self
        for c in self.children:
            if isinstance(c, Element):
                yield from c.iter()

    def find_all(self, tag: str | None = None, **attrs: str) -> list[Element]:
        """Elements below (and including) this one with the tag and attribute values given
        (``class_`` matches one of the space-separated classes)."""
        out = []
        for e in self.iter():
            if tag is not None and e.tag != tag:
                continue
            ok = True
            for k, v in attrs.items():
                if k == "class_":
                    ok = v in e.attrs.get("class", "").split()
                else:
                    ok = e.attrs.get(k) == v
                if not ok:
                    break
            if ok:
                out.append(e)
        return out

    def find(self, tag: str | None = None, **attrs: str) -> Element | None:
        found = self.find_all(tag, **attrs)
        return found[0] if found else None

    def text(self) -> str:
        """All text below this element, whitespace collapsed (``style`` and ``svg`` excluded)."""
        parts: list[str] = []

        def walk(e: Element) -> None:
            for c in e.children:
                if isinstance(c, Element):
                    if c.tag not in ("style", "script", "svg"):
                        walk(c)
                else:
                    parts.append(c)

        walk(self)
        return " ".join(" ".join(parts).split())


class _TreeBuilder(HTMLParser):
    def __init__(self) -> None:
        super().__init__(convert_charrefs=True)
        self.root = Element("#document")
        self.stack = [self.root]

    def handle_starttag(self, tag, attrs):
        e = Element(tag, {k: (v if v is not None else "") for k, v in attrs})
        self.stack[-1].children.append(e)
        if tag not in _VOID:
            self.stack.append(e)

    def handle_startendtag(self, tag, attrs):
        self.stack[-1].children.append(Element(tag, {k: v or "" for k, v in attrs}))

    def handle_endtag(self, tag):
        for k in range(len(self.stack) - 1, 0, -1):
            if self.stack[k].tag == tag:
                del self.stack[k:]
                return

    def handle_data(self, data):
        self.stack[-1].children.append(data)


def parse(text: str) -> Element:
    """The element tree of an HTML document (as serialised by :func:`dump_dom`)."""
    builder = _TreeBuilder()
    builder.feed(text)
    builder.close()
    return builder.root
