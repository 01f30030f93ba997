"""Peer cross-check against Hopsan's open-loop servo valve + cylinder + mass + stiff spring case:
every signal, the oil-spring resonance and the steady force, beside Hopsan's own 1e-4 s against
1e-5 s step sensitivity.

Usage: python scripts/hopsan_valve_cylinder_spring.py [OUT_DIR]
(default runs/hopsan-valve-cylinder-spring): writes OUT_DIR/hopsan_valve_cylinder_spring.png
(twin against Hopsan: spool, pressures, position, velocity, force) and prints the table.
"""

from __future__ import annotations

import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

from twin.experiments import hopsan as hps


def main() -> None:
    out = Path(sys.argv[1] if len(sys.argv) > 1 else "runs/hopsan-valve-cylinder-spring")
    out.mkdir(parents=True, exist_ok=True)
    twin = hps.run_valve_cylinder_spring()
    hopsan = hps.load_vcs_run()
    cmp = hps.compare_vcs(twin, hopsan, hps.load_vcs_run(hps.VCS_CSV_FINE))
    print("| signal | range | twin - Hopsan 1e-4 s: RMS / max [% of range] | "
          "Hopsan 1e-5 s - 1e-4 s: RMS / max [% of range] |")  # fmt: skip
    print("|---|---|---|---|")
    for key, s in cmp["signals"].items():
        own = cmp["hopsan_self"]["signals"][key]
        print(f"| {key} | {s['range']:.4g} | {s['rms_pct_of_range']:.3f} / "
              f"{s['max_pct_of_range']:.2f} | {own['rms_pct_of_range']:.3f} / "
              f"{own['max_pct_of_range']:.2f} |")  # fmt: skip
    r, f = cmp["ringing"], cmp["steady_force"]
    print(f"\nringing: twin {r['twin_hz']:.2f} Hz (zeta {r['twin_zeta']:.3f}), Hopsan "
          f"{r['hopsan_hz']:.2f} Hz (zeta {r['hopsan_zeta']:.3f}), {r['error_pct']:+.2f} %; "
          f"Hopsan at 1e-5 s {cmp['hopsan_self']['ringing_fine_hz']:.2f} Hz")  # fmt: skip
    print(f"steady force: twin {f['twin_n']:.2f} N, Hopsan {f['hopsan_n']:.2f} N "
          f"({f['error_pct']:+.2e} %)")  # fmt: skip
    fig, axes = plt.subplots(5, 1, figsize=(9, 12), sharex=True)
    for ax, key, unit, scale in zip(
        axes, ("spool_position", "p_a", "piston_position", "piston_velocity", "spring_force"),
        ("mm", "MPa", "mm", "m/s", "kN"), (1e3, 1e-6, 1e3, 1.0, 1e-3), strict=True,
    ):  # fmt: skip
        ax.plot(hopsan["time"], hopsan[key] * scale, label="Hopsan 2.24 (1e-4 s)")
        ax.plot(twin["time"], twin[key] * scale, "--", label="twin")
        ax.set_ylabel(f"{key} [{unit}]")
        ax.grid(True)
    axes[0].legend()
    axes[-1].set_xlabel("time [s]")
    fig.tight_layout()
    png = out / "hopsan_valve_cylinder_spring.png"
    fig.savefig(png, dpi=100)
    print(f"\nplot {png}")


if __name__ == "__main__":
    main()
