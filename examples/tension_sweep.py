"""Example script: one design jammed against unjammed, a small wire-tension study, the figures.

    python examples/tension_sweep.py [OUT_DIR]      # writes OUT_DIR/hysteresis.html (default .)

The same library calls work in a notebook (examples/quickstart.ipynb shows them there).
"""

from __future__ import annotations

import sys
from pathlib import Path

from scalejam_core import Scenario
from scalejam_core.figures import hysteresis_figure


def main(out_dir: Path) -> int:
    base = Scenario.from_preset("tension")
    print("f_t [N]  peak force jammed [N]  jammed/unjammed peak force")
    for f_t in (2.0, 5.0, 10.0):
        cmp = base.with_values({"f_t": f_t}).run()
        ratio = cmp.ratios.peak_force  # None where the unjammed peak is 0
        print(f"{f_t:7.1f}  {cmp.jammed.metrics.peak_force_N:22.4g}  "
              f"{'-' if ratio is None else format(ratio, '.3g'):>26}")
    fig = hysteresis_figure(base.run())
    path = out_dir / "hysteresis.html"
    fig.write_html(path, include_plotlyjs=True)  # opens offline
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main(Path(sys.argv[1]) if len(sys.argv) > 1 else Path(".")))
