"""The control loader's phenomena measured ([CL], SPEC 3; twin/analysis/loader.py and
loader_study.py, figures twin/viz/loader.py).

    python scripts/loader_phenomena.py [OUT] [--quick]

Prints, and writes as Markdown under OUT (default runs/loader-phenomena) with four figures:
the Fig. 17 stability map of the error dynamics at the loop rate with the twin's verdicts on a
(Kp, Kd) grid and their agreement; the describing-function limit cycle of the saturated loop
against the twin; the damping sweep of the model stick after a short push (decays or
sustained, amplitude and frequency against the describing function, the plant under the
current limit); the transient before the sustained oscillation (spectrum, divergence of two
nearby runs, Poincare section); the mismatched-feel table; the analytic checks of the stick.
``--quick`` uses a coarse verdict grid and fewer cases (the script test).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from twin.analysis.loader_study import phenomena
from twin.viz.loader import phenomena_figures


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("out", nargs="?", default="runs/loader-phenomena", help="output folder")
    ap.add_argument("--quick", action="store_true", help="coarse grid, fewer cases")
    args = ap.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    ph = phenomena(quick=args.quick)
    text = "\n".join(f"## {title}\n\n{body}\n" for title, body in ph["tables"])
    print(text)
    (out / "loader_phenomena.md").write_text(text)
    figures = phenomena_figures(ph, out)
    print(f"tables     {out / 'loader_phenomena.md'}")
    for f in figures:
        print(f"figure     {f}")


if __name__ == "__main__":
    main()
