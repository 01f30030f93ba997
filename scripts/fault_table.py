"""The fault catalogues' tables: every injected fault with and without the supervisor.

    python scripts/fault_table.py [--out runs/faults] [--no-baseline] [--loader | --all]

Prints the Markdown table (trip cause, trip time after the fault, peak force on the actuator
under test against its limit, and the same fault without the supervisor) and writes it with the
rows as JSON under ``--out``. ``--loader`` prints the control loader's table instead (trip
cause and time, the stick's peak angle against its stops, the motor torque from the trip on);
``--all`` prints both.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from twin.analysis.faults import (
    fault_table,
    format_fault_table,
    format_loader_fault_table,
    loader_fault_table,
)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="runs/faults", help="folder for the runs and the table")
    ap.add_argument("--no-baseline", action="store_true",
                    help="skip the runs without the supervisor")  # fmt: skip
    which = ap.add_mutually_exclusive_group()
    which.add_argument("--loader", action="store_true", help="the control loader's table only")
    which.add_argument("--all", action="store_true", help="the air-load and the loader tables")
    args = ap.parse_args()
    out = Path(args.out)
    tables = []
    if not args.loader:
        tables.append(("fault_table", fault_table, format_fault_table))
    if args.loader or args.all:
        tables.append(("loader_fault_table", loader_fault_table, format_loader_fault_table))
    for name, run, fmt in tables:
        rows = run(out, without=not args.no_baseline)
        table = fmt(rows)
        print(table)
        (out / f"{name}.md").write_text(table + "\n")
        (out / f"{name}.json").write_text(json.dumps(rows, indent=1) + "\n")
        print(f"\ntable      {out / f'{name}.md'}\n")


if __name__ == "__main__":
    main()
