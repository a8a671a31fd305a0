#!/usr/bin/env python3
"""Regenerate web/public/models/body-charts.json: each bundled region's skin chart, the map
that places its phantom on the body model (husp/body/skin_chart.py, docs/body-registration.md).
Run it after changing body.glb, a region's placement (husp/body/landmarks.py) or a region's
extent or landmarks; tests/test_body_registration.py checks the file is current.

    .venv/bin/python scripts/make_body_charts.py [--only REGION ...]

Needs trimesh and rtree (the `dev` extra).
"""

import argparse
import json
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
OUT = REPO / "web" / "public" / "models" / "body-charts.json"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--out", type=Path, default=OUT, help="output (default: %(default)s)")
    ap.add_argument("--only", nargs="*", help="rebuild these regions, keep the others' charts")
    args = ap.parse_args()
    sys.path.insert(0, str(REPO))
    from husp.body.skin_chart import build_charts

    fresh = build_charts(args.only)
    if args.only and args.out.exists():
        old = json.loads(args.out.read_text())
        old["regions"].update(fresh["regions"])
        fresh = old
    args.out.write_text(json.dumps(fresh, separators=(",", ":")) + "\n")
    print(f"{args.out}: {', '.join(sorted(fresh['regions']))}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
