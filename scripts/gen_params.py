#!/usr/bin/env python3
"""Write what is generated from the nodes' parameter dataclasses: each node package's
``config/<node>.yaml`` and the parameter tables of ``src/pcaif_graph/README.md``
(:mod:`pcaif_graph.parameter_docs`). ``--check``: write nothing, exit 1 naming the files that differ."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from pcaif_graph.parameter_docs import generated_files

ROOT = Path(__file__).resolve().parents[1]


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--check", action="store_true", help="only check that the files are up to date")
    args = p.parse_args()
    stale = []
    for path, text in generated_files(ROOT).items():
        if path.read_text() != text:
            stale.append(path)
            if not args.check:
                path.write_text(text)
                print(f"wrote {path.relative_to(ROOT)}")
    if args.check and stale:
        print("out of date (run scripts/gen_params.py): " + ", ".join(str(p.relative_to(ROOT)) for p in stale),
              file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
