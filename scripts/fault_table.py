"""The fault catalogue's table: every injected fault with and without the rig supervisor.

    python scripts/fault_table.py [--out runs/faults] [--no-baseline]

Prints the Markdown table (trip cause, trip time after the fault, peak force on the actuator
under test against its limit, and the same fault without the supervisor) and writes it with the
rows as JSON under ``--out``.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from twin.analysis.faults import fault_table, format_fault_table


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="runs/faults", help="folder for the runs and the table")
    ap.add_argument("--no-baseline", action="store_true",
                    help="skip the runs without the supervisor")  # fmt: skip
    args = ap.parse_args()
    out = Path(args.out)
    rows = fault_table(out, without=not args.no_baseline)
    table = format_fault_table(rows)
    print(table)
    (out / "fault_table.md").write_text(table + "\n")
    (out / "fault_table.json").write_text(json.dumps(rows, indent=1) + "\n")
    print(f"\ntable      {out / 'fault_table.md'}")


if __name__ == "__main__":
    main()
