# Calibrates the feed-forward's DUT models from the shipped calibration records ([AL] 6.1,
# Figures 17 and 19): runs ema-calibration-steps and sha-calibration-steps and fits the EMA
# model (J_m, B, K_t) and the SHA model (K_p, w, delta, valve limits) with Complex-RF, as
# `twin run ... && twin calibrate ...` do, and prints the scenario fragments. The station parts
# (twin/config/parts.py) carry the values this prints.
import argparse
import tempfile
from pathlib import Path

from twin.analysis.dut_calibration import calibrate_from_scenario


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--out", help="where the records go (default: a temporary folder)")
    ap.add_argument("--max-evals", type=int, default=8000)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(args.out or tmp)
        for model in ("ema", "sha"):
            _, toml = calibrate_from_scenario(model, out / model, max_evals=args.max_evals)
            print(toml)


if __name__ == "__main__":
    main()
