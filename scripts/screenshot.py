"""Screenshots of the real running explorer, taken in headless Chromium, for the README.

    pip install -e '.[test]' && python scripts/screenshot.py     # needs Debian's chromium

Writes static/explorer-tension.png (1600 x 1000) and static/explorer-bending.png (1280 x 800,
the bent module with its pressure extension and a design pinned). The screenshots of the
explorer before issue 10's rework are kept in static/before/.
"""

from __future__ import annotations

import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

from browser import PLOTS_READY, chromium_page, unavailable_reason  # noqa: E402
from scalejam_app.server import Explorer  # noqa: E402


def shoot(query: str, out: Path, size: tuple[int, int], pin: bool = False) -> None:
    ex = Explorer(host="127.0.0.1", port=0, fast_render=True)
    try:
        with chromium_page(size) as page:
            if pin:  # pin the preset, then open the link: the pin's curves show dashed
                page.goto(ex.url + "?" + query.split("&", maxsplit=1)[0])
                page.wait_for_function(PLOTS_READY, timeout=90_000)
                page.get_by_text("Compare (pins)", exact=True).click()
                page.get_by_text("Pin as A").click()
                page.get_by_text("Pin as B").first.wait_for(timeout=90_000)
                page.reload()
            page.goto(ex.url + "?" + query)
            page.wait_for_function(PLOTS_READY, timeout=90_000)
            page.wait_for_timeout(2500)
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
    shoot("preset=tension", ROOT / "static" / "explorer-tension.png", (1600, 1000))
    shoot("preset=bending-bent&f_t=3", ROOT / "static" / "explorer-bending.png", (1280, 800),
          pin=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
