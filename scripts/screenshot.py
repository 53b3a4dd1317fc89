"""Screenshots of the real running explorer, taken in headless Chromium, for the README.

    pip install -e '.[test]' && python scripts/screenshot.py     # needs Debian's chromium

Writes static/explorer-tension.png and static/explorer-bending.png.
"""

from __future__ import annotations

import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

from browser import PLOTS_READY, chromium_page, unavailable_reason  # noqa: E402

from app.server import Explorer  # noqa: E402


def shoot(preset: str, out: Path) -> None:
    ex = Explorer(host="127.0.0.1", port=0, preset=preset, fast_render=True)
    try:
        with chromium_page((1500, 950)) as page:
            page.goto(ex.url)
            page.wait_for_function(PLOTS_READY, timeout=90_000)
            page.wait_for_timeout(1500)
            close = page.locator("button.mantine-Notification-closeButton")
            for i in range(close.count()):  # the SwiftShader notice is not part of the app
                close.nth(i).click()
            page.wait_for_timeout(500)
            page.screenshot(path=str(out))
    finally:
        ex.stop()
    print(f"wrote {out}")


def main() -> int:
    reason = unavailable_reason()
    if reason:
        print(f"cannot take screenshots: {reason}", file=sys.stderr)
        return 1
    shoot("tension", ROOT / "static" / "explorer-tension.png")
    shoot("bending-bent", ROOT / "static" / "explorer-bending.png")
    return 0


if __name__ == "__main__":
    sys.exit(main())
