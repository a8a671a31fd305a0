"""`husp cases build` and `husp cases preview`: the bundled cases the project makes itself."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path


def _build(args: argparse.Namespace) -> int:
    try:
        from husp.phantom import library
        from husp.phantom.build import build_all
    except ValueError as e:  # library.RegionError: a region folder that cannot be read
        print(f"husp cases build: {e}", file=sys.stderr)
        return 1

    spacing = dict.fromkeys(library.REGIONS, args.spacing) if args.spacing else None
    rep = build_all(args.out, force=args.force, spacing_mm=spacing, jobs=args.jobs)
    for c in rep["cached"]:
        print(f"cached  {c}")
    for c in rep["built"]:
        print(f"built   {c}")
    for c in rep["real_cached"]:
        print(f"cached  {c} (real)")
    for c in rep["real_installed"]:
        print(f"installed {c} (real, from husp/realcases)")
    per_region = ", ".join(
        f"{k} {v:g} s wall / {rep['cpu_seconds'][k]:g} s CPU" for k, v in rep["regions"].items()
    )
    print(
        f"{len(rep['built'])} built, {len(rep['cached'])} cached in {rep['seconds']:.1f} s"
        + (f" ({per_region})" if per_region else "")
        + f"; generator hash {rep['hash']}; cases in {args.out}"
    )
    if args.preview:
        return _preview(argparse.Namespace(dir=args.out, out=args.preview))
    return 0


def _preview(args: argparse.Namespace) -> int:
    from husp.cases import CaseError
    from husp.phantom.preview import preview_cases

    root = Path(args.dir)
    dirs = sorted(p.parent for p in root.glob("*/case.json"))
    if not dirs:
        print(f"husp cases preview: no cases under {root}", file=sys.stderr)
        return 1
    try:
        for png in preview_cases(dirs, Path(args.out)):
            print(png)
    except CaseError as e:
        print(f"husp cases preview: {e}", file=sys.stderr)
        return 1
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    from husp.phantom.build import DEFAULT_OUT

    p = sub.add_parser(
        "cases",
        help="the bundled cases (procedural phantom + B-mode synthesis): build, preview",
        description="The bundled MSK cases the project generates itself (docs/phantom.md).",
    )
    csub = p.add_subparsers(dest="cases_command", metavar="SUBCOMMAND", required=True)
    b = csub.add_parser(
        "build",
        help="build every bundled case (cached)",
        description="Generate the phantoms, synthesise B-mode volumes and tagged sweeps, and "
        "write each case with the case library's writer. Cases whose generator hash "
        "(code + parameters) matches are kept; --force rebuilds them.",
    )
    b.add_argument("--out", default=str(DEFAULT_OUT), help="output folder (default: %(default)s)")
    b.add_argument("--force", action="store_true", help="rebuild even when cached")
    b.add_argument("--jobs", type=int, default=2, help="worker processes (default: 2)")
    b.add_argument(
        "--spacing",
        type=float,
        default=None,
        metavar="MM",
        help="voxel size for every region instead of its cases.toml's (0.2 mm wrist and "
        "knee, 0.25 mm thigh); coarser builds faster and looks worse",
    )
    b.add_argument("--preview", metavar="PNGDIR", help="also render the target previews here")
    b.set_defaults(func=_build)
    v = csub.add_parser(
        "preview",
        help="render each target's image with its contours to PNG",
        description="For every case under DIR and every target, render the image at the "
        "target pose with the image engine and the contours traced from the label volume.",
    )
    v.add_argument("dir", metavar="DIR", help="a folder of cases (e.g. from `husp cases build`)")
    v.add_argument("--out", required=True, metavar="PNGDIR", help="where the PNGs go")
    v.set_defaults(func=_preview)
