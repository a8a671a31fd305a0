"""`husp case check`, `husp import`, `husp reconstruct`: the case library's commands."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from husp.cases.errors import CaseError


def _check(args: argparse.Namespace) -> int:
    from husp.cases.format import load_case

    try:
        t0 = time.perf_counter()
        case = load_case(args.case_dir)
        dt = time.perf_counter() - t0
    except CaseError as e:
        print(f"husp case check: INVALID: {e}", file=sys.stderr)
        return 1
    print(case.summary())
    print(f"OK (loaded and validated in {dt * 1e3:.0f} ms)")
    return 0


def _reconstruction_options(args, plus_settings: dict | None):
    from husp.cases.importers.plus_config import ReconstructionSettings
    from husp.cases.reconstruct import ReconstructionOptions

    if plus_settings and not args.ignore_plus_settings:
        opts = ReconstructionOptions.from_plus(ReconstructionSettings.from_dict(plus_settings))
    else:
        opts = ReconstructionOptions()
    if args.spacing is not None:
        opts.spacing_mm = (args.spacing,) * 3
    if args.interpolation:
        opts.interpolation = args.interpolation
        if opts.interpolation == "linear":
            opts.mean_rule = "exact"
    if args.compounding:
        opts.compounding = args.compounding
    if args.mean_rule:
        opts.mean_rule = args.mean_rule
    if args.no_fill_holes:
        opts.fill_holes = False
    if getattr(args, "clip", None):
        opts.clip_origin, opts.clip_size = tuple(args.clip[:2]), tuple(args.clip[2:])
        opts.plus_mf_columns = False  # given in the case's own (marker-left) pixels
    if getattr(args, "roi", None):
        lo, hi = args.roi[:3], args.roi[3:]
        if any(b <= a for a, b in zip(lo, hi, strict=True)):
            raise CaseError("--roi", None, "needs XMIN YMIN ZMIN XMAX YMAX ZMAX with min < max")
        opts.origin_mm = tuple(lo)
        opts.size_vox = tuple(
            int((b - a) // s) + 1 for a, b, s in zip(lo, hi, opts.spacing_mm, strict=True)
        )
    return opts


def _import(args: argparse.Namespace) -> int:
    from husp.cases.format import save_case
    from husp.cases.importers import import_recording

    try:
        _check_shape_args(args)  # before the (slow) import
        case, report = import_recording(
            args.sequence, args.config, progress=not args.quiet, reference=args.reference
        )
        case = _shape_import(case, args)
        if args.volume_spacing:
            from husp.cases.reconstruct import reconstruct

            args.spacing, args.interpolation, args.compounding = args.volume_spacing, None, None
            args.mean_rule, args.no_fill_holes, args.ignore_plus_settings = None, False, False
            opts = _reconstruction_options(args, case.provenance.get("plus_volume_reconstruction"))
            case.volume = reconstruct(case.frames, opts, progress=not args.quiet).volume
        save_case(case, args.out, overwrite=args.overwrite)
    except CaseError as e:
        print(f"husp import: {e}", file=sys.stderr)
        return 1
    print(report.text())
    print(f"wrote {args.out}")
    return 0


def _check_shape_args(args: argparse.Namespace) -> None:
    from husp.cases.crop import parse_box
    from husp.cases.placement import BODY_REGIONS, BODY_SIDES, SWEEPS

    placing = [args.region, args.side, args.sweep]
    if any(v is not None for v in placing) and any(v is None for v in placing):
        raise CaseError("husp import", None, "--region, --side and --sweep go together")
    for flag, value, allowed in (
        ("--region", args.region, BODY_REGIONS),
        ("--side", args.side, BODY_SIDES),
        ("--sweep", args.sweep, SWEEPS),
    ):
        if value is not None and value.lower() not in allowed:
            raise CaseError(flag, None, f"{value!r}: must be one of {', '.join(allowed)}")
    if args.crop and args.crop != "auto":
        parse_box(args.crop)


def _shape_import(case, args: argparse.Namespace):
    """--crop, then --region/--side/--sweep (docs/importing.md)."""
    if args.crop:
        from husp.cases.crop import content_box, crop_case, parse_box

        box = content_box(case) if args.crop == "auto" else parse_box(args.crop)
        case = crop_case(case, box)
        print(f"cropped to x {box[0]}..{box[2]}, y {box[1]}..{box[3]} px")
    if args.region is not None:
        from husp.cases.placement import place_on_body

        case = place_on_body(case, args.region, args.side, args.sweep)
    return case


def _export(args: argparse.Namespace) -> int:
    from husp.cases.share import export_case

    try:
        out = export_case(args.case_dir, args.out, overwrite=args.overwrite)
    except CaseError as e:
        print(f"husp case export: {e}", file=sys.stderr)
        return 1
    print(f"wrote {out} ({out.stat().st_size} bytes)")
    return 0


def _import_shared(args: argparse.Namespace) -> int:
    from husp.cases.share import import_case
    from husp.server.cli import DEFAULT_CASES

    try:
        dest = import_case(args.file, args.library or DEFAULT_CASES, overwrite=args.overwrite)
    except CaseError as e:
        print(f"husp case import: {e}", file=sys.stderr)
        return 1
    print(f"imported into {dest}")
    return 0


def _reconstruct(args: argparse.Namespace) -> int:
    from husp.cases.format import load_case
    from husp.cases.reconstruct import compare_volumes, reconstruct
    from husp.cases.volume import read_volume, write_volume

    try:
        src = Path(args.case_dir)
        if src.is_file() and not src.name.lower().endswith((".zip", ".tar", ".tgz", ".tar.gz")):
            from husp.cases.importers import import_recording

            case, _ = import_recording(src, args.config, progress=not args.quiet)
        else:
            case = load_case(src)
        if case.frames is None:
            raise CaseError(str(src), "image_source.frames", "reconstruction needs tagged frames")
        opts = _reconstruction_options(args, case.provenance.get("plus_volume_reconstruction"))
        t0 = time.perf_counter()
        rec = reconstruct(case.frames, opts, progress=not args.quiet)
        dt = time.perf_counter() - t0
        write_volume(Path(args.out), rec.volume)
        print(
            f"{case.frames.count} frames -> {'x'.join(map(str, rec.volume.shape))} voxels at "
            f"{'x'.join(f'{s:g}' for s in rec.volume.spacing)} mm ({opts.interpolation}, "
            f"{opts.compounding}/{opts.mean_rule}, holes {'filled' if opts.fill_holes else 'kept'}"
            f") in {dt:.1f} s; filled {rec.filled.mean():.1%}; wrote {args.out}"
        )
        print(f"origin {' '.join(f'{v:.4f}' for v in rec.volume.origin)} mm")
        if args.compare:
            ref = read_volume(Path(args.compare))
            cmp = compare_volumes(rec.volume, rec.filled, ref)
            print(f"vs {Path(args.compare).name}: {cmp.text()}")
            if args.plot:
                from husp.cases.plots import plot_volume_comparison

                plot_volume_comparison(rec.volume, ref, Path(args.plot), cmp.text()[:110])
                print(f"wrote {args.plot}")
    except CaseError as e:
        print(f"husp reconstruct: {e}", file=sys.stderr)
        return 1
    return 0


def _add_recon_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--interpolation", choices=("nearest", "linear"), help="pixel distribution")
    p.add_argument("--compounding", choices=("mean", "maximum", "latest"))
    p.add_argument(
        "--mean-rule",
        choices=("exact", "plus"),
        help="exact mean, or PLUS's integer running mean (nearest only)",
    )
    p.add_argument("--no-fill-holes", action="store_true", help="leave unreached voxels at 0")
    p.add_argument(
        "--ignore-plus-settings",
        action="store_true",
        help="do not use the PLUS VolumeReconstruction settings stored with the case",
    )


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "case",
        help="work with one case (check, export, import)",
        description="Commands on a single case directory or archive (docs/case-format.md).",
    )
    csub = p.add_subparsers(dest="case_command", metavar="SUBCOMMAND", required=True)
    c = csub.add_parser(
        "check",
        help="validate a case and print a summary",
        description="Load CASE_DIR (directory, .zip or .tar) with full validation; print a "
        "summary and exit 0, or print the first problem (file: field: message) and exit 1.",
    )
    c.add_argument("case_dir", metavar="CASE_DIR")
    c.set_defaults(func=_check)
    c = csub.add_parser(
        "export",
        help="pack a case folder into one .zip to share",
        description="Validate CASE_DIR and pack it into one .zip file (the archive the "
        "library reads in place); an existing FILE is kept unless --overwrite.",
    )
    c.add_argument("case_dir", metavar="CASE_DIR")
    c.add_argument("--out", metavar="FILE", required=True, help="the .zip to write")
    c.add_argument("--overwrite", action="store_true", help="replace an existing FILE")
    c.set_defaults(func=_export)
    c = csub.add_parser(
        "import",
        help="add a shared case file to a case library",
        description="Validate FILE (a .zip or .tar of a case) and unpack it into the "
        "library as a folder named by the case's id; a case of that id is kept unless "
        "--overwrite.",
    )
    c.add_argument("file", metavar="FILE")
    c.add_argument(
        "--library", metavar="DIR", help="case library (default: the app's, cache/cases)"
    )
    c.add_argument("--overwrite", action="store_true", help="replace a case of the same id")
    c.set_defaults(func=_import_shared)

    p = sub.add_parser(
        "import",
        help="import a tracked ultrasound recording as a case",
        description="Import a PLUS sequence (.mha, .mhd+.raw, .seq.nrrd/.igs.nrrd) with an "
        "optional PLUS device-set XML (ImageToProbe calibration, reconstruction settings), "
        "or a CSV table of PNG/DICOM images with poses, into a case directory. Frames with "
        "INVALID transforms are skipped and counted.",
    )
    p.add_argument("sequence", metavar="SEQUENCE")
    p.add_argument("--config", metavar="XML", help="PLUS device-set configuration")
    p.add_argument("--out", metavar="CASE_DIR", required=True)
    p.add_argument("--overwrite", action="store_true", help="replace an existing CASE_DIR")
    p.add_argument(
        "--reference",
        metavar="NAME",
        help="the coordinate frame to place the frames in (default Reference); the error "
        "for a recording without one lists the frames it has",
    )
    p.add_argument(
        "--crop",
        metavar="auto|X0,Y0,X1,Y1",
        help="cut the frames to their image: auto finds the black/constant borders; or a "
        "box in pixels (columns X0..X1-1, rows Y0..Y1-1)",
    )
    p.add_argument("--region", help="place on the body: wrist, forearm, thigh, groin, knee")
    p.add_argument("--side", help="with --region: left or right")
    p.add_argument(
        "--sweep",
        metavar="AXIS",
        help="with --region: the way the probe moved: proximal, distal, medial, lateral",
    )
    p.add_argument(
        "--volume-spacing",
        type=float,
        metavar="MM",
        help="also reconstruct a volume at this spacing (for reslicing)",
    )
    p.add_argument("--quiet", action="store_true", help="no progress bars")
    p.set_defaults(func=_import)

    p = sub.add_parser(
        "reconstruct",
        help="freehand 3-D reconstruction of a case's frames into a volume",
        description="Reconstruct the tracked frames of CASE_DIR (or of a sequence file, "
        "imported on the fly with --config) into a voxel volume and write it as .nrrd or "
        ".mha (3D Slicer opens both). PLUS settings stored at import are used unless "
        "overridden; --compare prints the voxel-wise agreement with a reference volume.",
    )
    p.add_argument("case_dir", metavar="CASE_DIR")
    p.add_argument("--spacing", type=float, metavar="MM", help="voxel size (default 0.5 or PLUS's)")
    p.add_argument("--out", metavar="VOLUME", required=True, help="VOLUME.nrrd or VOLUME.mha")
    p.add_argument("--config", metavar="XML", help="PLUS config when CASE_DIR is a sequence")
    p.add_argument("--compare", metavar="REF", help="reference volume (.mha/.nrrd) to compare")
    p.add_argument("--plot", metavar="PNG", help="with --compare: central slices side by side")
    p.add_argument(
        "--clip",
        type=int,
        nargs=4,
        metavar=("U", "V", "W", "H"),
        help="use only this pixel rectangle of each frame (column, row, width, height)",
    )
    p.add_argument(
        "--roi",
        type=float,
        nargs=6,
        metavar="MM",
        help="output only this box of the recording frame: XMIN YMIN ZMIN XMAX YMAX ZMAX",
    )
    p.add_argument("--quiet", action="store_true", help="no progress bars")
    _add_recon_args(p)
    p.set_defaults(func=_reconstruct)
