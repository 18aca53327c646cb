"""A page rendered by headless Chromium (Debian's ``chromium``; .ci/run installs it): the DOM
after load, with every image's state and every script error the page raised marked on it."""

from __future__ import annotations

import shutil
import subprocess
import tempfile
from pathlib import Path

CHROMIUM = "chromium"
FLAGS = (
    "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
    "--disable-background-networking", "--disable-component-update", "--disable-sync",
    "--enable-logging=stderr", "--v=0", "--virtual-time-budget=20000",
)  # fmt: skip
# Run after the page loads: each <img> marked loaded or broken, console errors and uncaught
# errors collected on <body> (the page itself has no script; this one is added to a copy).
PROBE_SCRIPT = """<script>
window.__errors = [];
const origError = console.error;
console.error = (...a) => { window.__errors.push(a.join(' ')); origError(...a); };
window.addEventListener('error', e => window.__errors.push(String(e.message || e.type)), true);
window.addEventListener('load', () => {
  for (const img of document.images) {
    img.setAttribute('data-state', img.complete && img.naturalWidth > 0 ? 'loaded' : 'broken');
  }
  document.body.setAttribute('data-errors', JSON.stringify(window.__errors));
  document.body.setAttribute('data-checked', 'yes');
});
</script>"""


def chromium() -> str:
    """The Chromium binary; a missing one fails the test loudly (never a skip)."""
    path = shutil.which(CHROMIUM)
    assert path is not None, "chromium is not installed: apt-get install -y chromium (.ci/run does)"
    return path


def render(page: Path, timeout: float = 120) -> tuple[str, str]:
    """(the DOM after load, Chromium's stderr) of ``page`` with :data:`PROBE_SCRIPT` added."""
    with tempfile.TemporaryDirectory() as tmp:
        copy = Path(tmp) / page.name
        text = page.read_text()
        copy.write_text(text.replace("<head>", "<head>" + PROBE_SCRIPT, 1))
        proc = subprocess.run(
            [chromium(), *FLAGS, f"--user-data-dir={tmp}/profile", "--dump-dom", copy.as_uri()],
            capture_output=True, text=True, timeout=timeout,
        )  # fmt: skip
    assert proc.returncode == 0, proc.stderr[-3000:]
    return proc.stdout, proc.stderr


def screenshot(page: Path, out: Path, size: str = "1280,1600", timeout: float = 120) -> Path:
    """A PNG of the top of ``page``, ``size`` pixels."""
    with tempfile.TemporaryDirectory() as tmp:
        subprocess.run(
            [chromium(), *FLAGS, f"--user-data-dir={tmp}/profile", f"--screenshot={out}",
             f"--window-size={size}", page.as_uri()],
            capture_output=True, text=True, timeout=timeout, check=True,
        )  # fmt: skip
    return out
