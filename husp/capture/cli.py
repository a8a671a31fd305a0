"""`husp capture`: record a scanner's images with the probe's pose and write a case
(docs/capture.md)."""

from __future__ import annotations

import argparse
import math
import shutil
import sys
from pathlib import Path

from husp.capture.part import PartError, PartWriter, part_dir_for, read_part
from husp.capture.poses import PoseError, open_poses
from husp.capture.recorder import CaptureError, record
from husp.capture.screen import Region, ScreenError, spacing_from_depth, spacing_from_scale
from husp.capture.video import VideoError, open_video
from husp.cases.errors import CaseError

EXIT_CANNOT_ALIGN = 3


def _fail(msg: str, code: int = 2) -> int:
    print(f"husp capture: {msg}", file=sys.stderr)
    return code


def _spacing_meta(args) -> dict:
    if args.scale_points is not None or args.scale_mm is not None:
        if args.scale_points is None or args.scale_mm is None:
            raise ScreenError("--scale-points and --scale-mm go together")
        mm = spacing_from_scale(args.scale_points, args.scale_mm)
        return {"spacing_from": f"scale {args.scale_points} = {args.scale_mm:g} mm", "mm_px": mm}
    if args.depth_mm is not None:
        if not math.isfinite(args.depth_mm) or args.depth_mm <= 0:
            raise ScreenError(f"--depth-mm {args.depth_mm}: must be a positive number of mm")
        return {"spacing_from": f"depth {args.depth_mm:g} mm", "depth_mm": args.depth_mm}
    return {}


def _mm_per_px(meta: dict) -> float:
    if meta.get("mm_px"):
        return float(meta["mm_px"])
    if meta.get("depth_mm") and meta.get("region"):
        return spacing_from_depth(float(meta["depth_mm"]), Region(*meta["region"]))
    raise ScreenError("no pixel spacing: give --depth-mm D, or --scale-points and --scale-mm")


def _run(args: argparse.Namespace) -> int:
    out_dir = Path(args.out)
    try:
        spacing = _spacing_meta(args)
        region = Region.parse(args.region) if args.region else None
    except ScreenError as e:
        return _fail(str(e))
    if args.finish:
        return _finish(Path(args.finish), out_dir, spacing, args)
    if not args.video or not args.probe:
        return _fail("give --video SOURCE and --probe PORT|virtual|replay:FILE|plus:FILE")
    if not spacing:
        return _fail("give the pixel spacing: --depth-mm D, or --scale-points and --scale-mm")
    if out_dir.exists() and any(out_dir.iterdir()):
        return _fail(f"{out_dir} exists and is not empty")
    try:
        video = open_video(args.video)
    except VideoError as e:
        return _fail(str(e))
    try:
        poses = open_poses(args.probe, profile=args.profile)
    except PoseError as e:
        video.stop()
        return _fail(str(e))
    part_dir = part_dir_for(out_dir)
    meta = {
        "video": video.label,
        "video_kind": video.kind,
        "probe": poses.label,
        "probe_kind": poses.kind,
        "frame_period_s": video.frame_period_s,
        **spacing,
    }
    try:
        part = PartWriter(part_dir, meta)
    except (PartError, OSError) as e:
        video.stop()
        poses.stop()
        return _fail(str(e))
    print(
        f"capture: {video.label} + {poses.label} -> {part_dir}; wiggle the probe for a few "
        "seconds first (rock and tilt it), Ctrl+C stops",
        file=sys.stderr,
    )
    try:
        result = record(video, poses, part, region=region, duration_s=args.duration)
    except (CaptureError, ScreenError) as e:
        if part.frames == 0:  # nothing recorded: leave no part folder in the way
            shutil.rmtree(part_dir, ignore_errors=True)
            return _fail(str(e))
        return _fail(f"{e} (what was recorded is in {part_dir})")
    for e in result.events:
        print(f"capture: {e}", file=sys.stderr)
    return _finish(part_dir, out_dir, {}, args)


def _finish(part_dir: Path, out_dir: Path, spacing: dict, args) -> int:
    from husp.capture.finish import finish

    try:
        data = read_part(part_dir)
        meta = {**data.meta, **spacing}
        mm = _mm_per_px(meta)
        data.meta = meta
        res = finish(
            data, out_dir, mm, lag_ms=args.lag_ms, title=args.title, keep_part=args.keep_part
        )
    except (PartError, ScreenError, CaseError, OSError) as e:
        return _fail(f"{e} (the recording stays in {part_dir})")
    lag = res.lag
    print(f"capture: {len(data.stamps_s)} frames, {len(data.poses)} poses", file=sys.stderr)
    if len(data.stamps_s) == 0:
        return _fail(f"no frame was recorded; no case written ({part_dir} kept)", 1)
    print(f"capture: temporal calibration: {lag.text()}", file=sys.stderr)
    if args.lag_ms is not None:
        print(f"capture: lag given: {args.lag_ms:g} ms (applied)", file=sys.stderr)
    for g in res.probe_gaps:
        print(f"capture: no poses from {g['from_s']} s to {g['to_s']} s (gap)", file=sys.stderr)
    if res.lag_applied_s is None:
        return _fail(
            f"cannot align: no frame tagged, no case written; the recording stays in "
            f"{part_dir} (`husp capture --finish {part_dir} --out {out_dir} --lag-ms MS`)",
            EXIT_CANNOT_ALIGN,
        )
    if res.untagged:
        print(
            f"capture: {res.untagged} frames without a pose (marked in the case's "
            f"provenance; kept in {part_dir})",
            file=sys.stderr,
        )
    if res.case_dir is None:
        return _fail(f"too few frames with a pose ({res.tagged}); no case written", 1)
    print(
        f"capture: wrote {res.case_dir}: {res.tagged} frames at {mm:.4g} mm/px",
        file=sys.stderr,
    )
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "capture",
        help="record a scanner's images with the probe's pose into a case",
        description="Record a real scanner's image stream (frame grabber, video file, DICOM "
        "cine, folder of stills) with the probe's pose, find the lag between them by "
        "temporal calibration over a wiggle, and write a case (docs/capture.md).",
    )
    p.add_argument(
        "--video",
        metavar="SOURCE",
        help="/dev/videoN, a video file, a DICOM cine or a folder of stills with timestamps.csv",
    )
    p.add_argument(
        "--probe",
        metavar="SPEC",
        help="PORT (the probe's serial port), virtual (--profile NAME), virtual:STREAM.csv, "
        "replay:FILE (a HUSP recording) or plus:FILE (a PLUS sequence)",
    )
    p.add_argument("--out", metavar="CASE_DIR", required=True, help="the case folder to write")
    p.add_argument("--depth-mm", type=float, metavar="D", help="the depth the image shows (mm)")
    p.add_argument(
        "--scale-points",
        metavar="x1,y1,x2,y2",
        help="two points on the scanner's depth scale (screen pixels)",
    )
    p.add_argument("--scale-mm", type=float, metavar="D", help="mm between the scale points")
    p.add_argument("--region", metavar="x,y,w,h", help="the image on the screen (default: found)")
    p.add_argument(
        "--lag-ms",
        type=float,
        metavar="MS",
        help="the video's lag behind the probe, instead of measuring it",
    )
    p.add_argument("--profile", metavar="NAME", help="motion profile of the virtual probe")
    p.add_argument("--duration", type=float, metavar="S", help="stop after S seconds")
    p.add_argument("--title", help="the case's title")
    p.add_argument("--keep-part", action="store_true", help="keep CASE_DIR.part afterwards")
    p.add_argument(
        "--finish", metavar="PART_DIR", help="make the case from an earlier capture's part folder"
    )
    p.set_defaults(func=_run)
