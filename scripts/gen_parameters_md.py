#!/usr/bin/env python3
"""Write docs/parameters.md from the nodes' parameter tables (``tsquad_bringup.node_params``).

    python scripts/gen_parameters_md.py            # write it
    python scripts/gen_parameters_md.py --check    # exit 1 if the committed page differs
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

PAGE = Path(__file__).resolve().parents[1] / "docs" / "parameters.md"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--check", action="store_true", help="only compare with the committed page")
    args = ap.parse_args(argv)
    from tsquad_bringup.node_params import markdown
    text = markdown()
    if args.check:
        same = PAGE.is_file() and PAGE.read_text(encoding="utf-8") == text
        print(f"{PAGE}: " + ("up to date" if same else "differs from the tables; run scripts/gen_parameters_md.py"))
        return 0 if same else 1
    PAGE.write_text(text, encoding="utf-8")
    print(f"wrote {PAGE}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
