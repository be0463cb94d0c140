"""Drive the WebGL2 and three.js pages from Python: a localhost server, headless Chromium, the pixels.

Used by tests/test_webgl2.py and bench/bench_webgl2.py::

    with serve(ROOT, extra={"/scratch/": tmp}) as base, chromium() as browser:
        out = render_page(browser, f"{base}/examples/webgl2/index.html", scene="/scratch/scene.json")
        out.image  # (H, W, 4) float32, row 0 at the top, alpha 0 where nothing was drawn

The server serves the repository root (the pages fetch ../../glsl/dist/300es and
./node_modules) plus any folders mounted under ``extra`` URL prefixes.
"""

from __future__ import annotations

import base64
import contextlib
import functools
import http.server
import shutil
import tempfile
import threading
import urllib.parse
from dataclasses import dataclass
from http import HTTPStatus
from pathlib import Path
from typing import Iterator

import numpy as np

#: Debian's chromium on SwiftShader (software Vulkan under ANGLE): the same everywhere, no GPU.
CHROMIUM_ARGS = ["--headless", "--no-sandbox", "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
                 "--disable-background-networking", "--disable-component-update", "--no-first-run", "--disable-sync"]


def chromium_path() -> str | None:
    """Debian's chromium, or None where it is not installed."""
    found = shutil.which("chromium")
    return found or ("/usr/bin/chromium" if Path("/usr/bin/chromium").is_file() else None)


class _Handler(http.server.SimpleHTTPRequestHandler):
    """Files under ``root``, and under ``extra``'s folders for their URL prefixes; no logging.

    Nothing outside the folder a URL maps to is served, symlinks resolved: a request for
    ``/scratch//etc/hostname``, ``/scratch/../x`` or a link pointing out of the folder gets 404.
    """

    extra: dict[str, Path] = {}

    def _served(self, path: str) -> Path | None:
        """The resolved file ``path`` (a request's URL path) names, or None where it leaves its folder."""
        clean = urllib.parse.unquote(urllib.parse.urlsplit(path).path)
        for prefix, folder in self.extra.items():
            if clean.startswith(prefix):
                base = Path(folder).resolve()
                # Leading slashes out: Path(folder) / "/etc/hostname" would be /etc/hostname.
                target = (base / clean[len(prefix):].lstrip("/")).resolve()
                break
        else:
            base = Path(self.directory).resolve()
            target = Path(super().translate_path(path)).resolve()
        return target if target.is_relative_to(base) else None

    def translate_path(self, path: str) -> str:
        target = self._served(path)
        if target is None:
            return ""  # send_head answers 404 before this is used
        # resolve() drops a trailing slash; send_head needs it to tell "dir/" from "file/".
        return str(target) + ("/" if urllib.parse.urlsplit(path).path.endswith("/") else "")

    def send_head(self):
        if self._served(self.path) is None:
            self.send_error(HTTPStatus.NOT_FOUND, "File not found")
            return None
        return super().send_head()

    def end_headers(self) -> None:
        self.send_header("Cache-Control", "no-store")  # a mutated file must not be served from cache
        super().end_headers()

    def log_message(self, format: str, *args) -> None:  # noqa: A002 - the base class's name
        pass


@contextlib.contextmanager
def serve(root: Path, extra: dict[str, Path] | None = None) -> Iterator[str]:
    """A localhost HTTP server on a free port in a thread; yields its base URL (no trailing /)."""
    handler = type("Handler", (_Handler,), {"extra": dict(extra or {})})
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0),
                                             functools.partial(handler, directory=str(root)))
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    try:
        yield f"http://127.0.0.1:{server.server_address[1]}"
    finally:
        server.shutdown()
        server.server_close()
        thread.join()


@contextlib.contextmanager
def chromium(executable: str | None = None):
    """Headless Chromium (SwiftShader WebGL2) with a fresh profile folder, via Playwright."""
    from playwright.sync_api import sync_playwright

    exe = executable or chromium_path()
    if exe is None:
        raise FileNotFoundError("chromium: not installed (Debian: apt-get install chromium)")
    profile = tempfile.mkdtemp(prefix="phongpack-chromium-")
    try:
        with sync_playwright() as p:
            context = p.chromium.launch_persistent_context(profile, executable_path=exe, headless=True,
                                                           args=CHROMIUM_ARGS)
            try:
                yield context
            finally:
                context.close()
    finally:
        shutil.rmtree(profile, ignore_errors=True)


@dataclass
class PageResult:
    """What a page published as window.result, the pixels decoded."""

    image: np.ndarray  # (H, W, 4) float32 (the float target) or uint8 (RGBA8), row 0 at the top
    float: bool
    info: dict  # everything else the page published (matrices, renderer, deltas)


class PageError(RuntimeError):
    """The page published window.pageError (a shader that does not compile, a missing file)."""


def open_page(browser, url: str, timeout_ms: float = 60_000):
    """A new page at ``url`` once it has published window.result; raises PageError on window.pageError.

    The caller closes the page it gets; on any error here (PageError, a timeout, a failed goto)
    the page is closed before the error leaves, so a browser driven for long keeps no stray pages.
    """
    page = browser.new_page()
    try:
        messages: list[str] = []
        page.on("console", lambda m: messages.append(m.text))
        page.goto(url)
        page.wait_for_function("() => window.result !== undefined || window.pageError !== undefined",
                               timeout=timeout_ms)
        error = page.evaluate("() => window.pageError")
        if error is not None:
            raise PageError(f"{url}: {error}" + (f" (console: {' | '.join(messages)})" if messages else ""))
    except BaseException:
        page.close()
        raise
    return page


def render_page(browser, page_url: str, scene: str, variant: str = "phong", target: str = "auto",
                glsl: str | None = None, program: str | None = None) -> PageResult:
    """Load ``page_url`` for ``scene`` (a URL) and ``variant``; the pixels it read back.
    ``program``: the URL of an export's program table as JSON (export_scene.program_json), drawn
    instead of the dist files."""
    params = {"scene": scene, "variant": variant, "target": target}
    if glsl is not None:
        params["glsl"] = glsl
    if program is not None:
        params["program"] = program
    page = open_page(browser, f"{page_url}?{urllib.parse.urlencode(params)}")
    try:
        result = page.evaluate("() => window.result")
    finally:
        page.close()
    raw = base64.b64decode(result.pop("data"))
    w, h = result["width"], result["height"]
    dtype = np.float32 if result["float"] else np.uint8
    image = np.frombuffer(raw, dtype=np.dtype(dtype).newbyteorder("<")).reshape(h, w, 4).astype(dtype)
    return PageResult(image=image, float=bool(result["float"]), info=result)
