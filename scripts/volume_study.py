"""[AL] Figure 13, the volume study: total load-cylinder volumes 2.9e-4, 5e-3, 10e-3 and
20e-3 m^3, the force-loop gain re-tuned to equal margins for each; prints the table (w_s, gain,
margins, bandwidth, static loop gain, DUT-step force error of the nonlinear twin) and writes the
open-loop Bode overlay.

Usage: python scripts/volume_study.py [OUT_DIR]   (default runs/volume-study)
"""

from __future__ import annotations

import sys
from pathlib import Path

from twin.analysis.design import F_HZ, bode_figure, volume_study
from twin.config import load_scenario


def main() -> None:
    out = Path(sys.argv[1]) if len(sys.argv) > 1 else Path("runs/volume-study")
    out.mkdir(parents=True, exist_ok=True)
    rows = volume_study(load_scenario("ema-locked-step"), run_dir=out)
    print(
        "| V total [m^3] | w_s [rad/s] | K_p [1/N] | GM [dB] | PM [deg] | f_gc [Hz] | "
        "BW [Hz] | K_p K_v | DUT-step error peak [N] | RMS [N] |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        print(
            f"| {r['volume_m3']:.3g} | {r['ws_rad_s']:.3g} | {r['gain_1_n']:.3g} | "
            f"{r['gain_margin_db']:.2f} | {r['phase_margin_deg']:.1f} | {r['crossover_hz']:.1f} | "
            f"{r['bandwidth_hz']:.1f} | {r['static_loop_gain']:.3g} | "
            f"{r['dut_step_force_error_peak_n']:.0f} | {r['dut_step_force_error_rms_n']:.0f} |"
        )
    curves = [(f"V = {r['volume_m3']:.3g} m^3, K_p = {r['gain_1_n']:.3g} 1/N", F_HZ,
               r["gain_1_n"] * r["plant"]) for r in rows]  # fmt: skip
    png = bode_figure(curves, out / "volume_study_bode.png",
                      title="open loop at equal margins (cf. [AL] Figure 13)")  # fmt: skip
    print(f"\nBode overlay: {png}")


if __name__ == "__main__":
    main()
