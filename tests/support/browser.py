"""Headless Chromium for the viewer's tests and its latency benchmark: Debian's binary, started
so that it reaches for no network (this machine's is closed) and needs no GPU."""

from __future__ import annotations

import socket

CHROMIUM = "/usr/bin/chromium"
"""Debian's ``chromium`` package (Playwright drives it; nothing is downloaded)."""

CHROMIUM_ARGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
]
"""Launch flags: no sandbox (root in CI), software rendering, no background connections."""

QUIET_JS = """() => new Promise(done => {
  let last = performance.now(), quick = 0;
  const tick = () => {
    const now = performance.now();
    quick = now - last < 25 ? quick + 1 : 0;
    last = now;
    if (quick >= 5) done(); else requestAnimationFrame(tick);
  };
  requestAnimationFrame(tick);
})"""
"""A page function that resolves when five frames in a row came at the display's rate (the
page has rendered what it was sent and is quiet)."""


def free_port() -> int:
    """A TCP port of 127.0.0.1 that is free now (for a viewer under test)."""
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return int(sock.getsockname()[1])
