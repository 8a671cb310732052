"""`georig calibrate IMAGE_OR_FOLDER_OR_VIDEO... --board COLSxROWS --square METRES -o CALIB.json`."""
from __future__ import annotations

import argparse


def _board(text: str) -> tuple[int, int]:
    parts = text.lower().replace("*", "x").split("x")
    try:
        cols, rows = (int(p) for p in parts)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: expected COLSxROWS inner corners, e.g. 9x6") from None
    return cols, rows


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "calibrate", help="intrinsic calibration from checkerboard images, folders or videos",
        description="Detect a checkerboard in images, folders and videos, keep the most varied views, solve a "
                    "pinhole (Brown-Conrady) or fisheye (Kannala-Brandt) model and judge it.")
    parser.add_argument("sources", nargs="*", metavar="IMAGE_OR_FOLDER_OR_VIDEO")
    parser.add_argument("--board", type=_board, metavar="COLSxROWS",
                        help="inner corners of the board, e.g. 9x6 for 10x7 squares (required with images)")
    parser.add_argument("--square", type=float, metavar="METRES", help="square size in metres (required with images)")
    parser.add_argument("--model", choices=("pinhole", "fisheye", "auto"), default="pinhole")
    parser.add_argument("-o", "--output", required=True, metavar="CALIB.json")
    parser.add_argument("--preview", metavar="DIR", help="write undistorted previews and the coverage map here")
    parser.add_argument("--export-opencv", metavar="FILE.yml", help="also write OpenCV FileStorage YAML")
    parser.add_argument("--export-colmap", metavar="FILE", help="also write a COLMAP cameras.txt")
    parser.add_argument("--export-metashape", metavar="FILE", help="also write a Metashape calibration XML")
    parser.add_argument("--max-views", type=int, default=100,
                        help="views kept by diversity selection for the final solve (100)")
    parser.add_argument("--sample-fps", type=float, default=5.0,
                        help="candidate frames per second of video (5); 0 = every frame")
    parser.add_argument("--spec-sheet", nargs=5, type=float, metavar=("FOCAL_MM", "SENSOR_W_MM", "SENSOR_H_MM",
                                                                       "WIDTH_PX", "HEIGHT_PX"),
                        help="no images: K from the data sheet (seed 003 eq. 16), no distortion, flagged as such")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    parser.set_defaults(run=run)


def run(args) -> int:
    from cli.terminal import summary, terminal_progress
    from core.calibration import calibrate
    from core.calibration import formats
    from core.errors import GeorigInputError

    if args.spec_sheet is not None:
        return _run_spec_sheet(args)
    if not args.sources or args.board is None or args.square is None:
        raise GeorigInputError("give images, folders or videos with --board COLSxROWS and --square METRES "
                               "(or --spec-sheet for a camera without calibration images)")
    if args.max_views < 3:
        raise GeorigInputError(f"--max-views {args.max_views}: at least 3")
    with terminal_progress(quiet=args.quiet) as progress:
        result = calibrate(args.sources, args.board, args.square, model=args.model, progress=progress,
                           max_views=args.max_views, sample_fps=args.sample_fps or None)
        formats.write_calibration_json(args.output, result.to_document())
        if args.export_opencv:
            formats.write_opencv_yaml(args.export_opencv, result.camera, result.rmse_px)
        if args.export_colmap:
            formats.write_colmap_cameras(args.export_colmap, result.camera)
        if args.export_metashape:
            formats.write_metashape_xml(args.export_metashape, result.camera)
        if args.preview:
            from core.calibration.preview import write_previews

            write_previews(args.preview, result, progress=progress)
    _print_report(result)
    found, used = result.n_found, result.n_used
    rejected = sum(v.status in ("rejected", "dropped") for v in result.views)
    cv = "n/a" if result.cross_validation_px is None else f"{result.cross_validation_px:.2f} px"
    summary(f"calibrated {result.model} {result.image_size[0]}x{result.image_size[1]}: {len(result.views)} frames, "
            f"{found} boards found, {used} used, {rejected} rejected; RMSE {result.rmse_px:.3f} px, coverage "
            f"{result.coverage_percent:.0f} %, cross-validation {cv}; verdict {result.verdict.upper()} "
            f"-> {args.output}")
    return 0


def _run_spec_sheet(args) -> int:
    from cli.terminal import summary
    from core.calibration import formats
    from core.calibration.specsheet import spec_sheet_document
    from core.camera.model import CameraModel
    from core.errors import GeorigInputError

    if args.sources:
        raise GeorigInputError("--spec-sheet takes no images: it is for a camera without calibration images")
    focal, sensor_w, sensor_h, width, height = args.spec_sheet
    document = spec_sheet_document(focal, (sensor_w, sensor_h), (int(width), int(height)))
    camera = CameraModel.from_dict(document)
    formats.write_calibration_json(args.output, document)
    if args.export_opencv:
        formats.write_opencv_yaml(args.export_opencv, camera)
    if args.export_colmap:
        formats.write_colmap_cameras(args.export_colmap, camera)
    if args.export_metashape:
        formats.write_metashape_xml(args.export_metashape, camera)
    print(f"warning    {document['health'][0]['message']}")
    summary(f"spec-sheet pinhole {camera.image_size[0]}x{camera.image_size[1]}: fx {camera.fx:.1f} px, "
            f"fy {camera.fy:.1f} px, no distortion; verdict {document['verdict'].upper()} -> {args.output}")
    return 0


def _print_report(result) -> None:
    print(f"model      {result.model}" + (f" ({result.model_reason})" if result.model_reason else ""))
    for p in result.parameters:  # value, 1-sigma, and why free or held (core.calibration.solve.parameter_report)
        sigma = f"+- {p['std']:.4g}" if p["free"] else "held"
        print(f"{p['name']:<10} {p['value']:12.6g} {sigma:<12} {p['reason']}")
    if result.uncertainty_px is not None:
        u = result.uncertainty
        halves = (f", halves {sum(u['split_px']) / len(u['split_px']):.3f} +- {u['split_spread_px']:.3f} px"
                  if u.get("split_px") else "")
        near = u.get("at_board_distance")
        near = f"; at the boards' distance {near['distance_m']:.2f} m: {near['rms_px']:.3f} px" if near else ""
        print(f"1-sigma    projection {result.uncertainty_px:.3f} px (RMS where the views put data; covariance "
              f"{u['covariance_px']:.3f} px{halves}{near})")
    hints = result.coverage.get("next_views") if result.coverage else None
    if hints:
        print("next views " + "; ".join(hints))
    counts = result.rejection_counts()
    if counts:
        print("rejected   " + "; ".join(f"{n} {reason}" for reason, n in sorted(counts.items())))
    if result.solution.dropped_corners:
        print(f"robust     {len(result.solution.dropped_corners)} outlier corners dropped (listed in the JSON)")
    not_selected = sum(v.status == "not selected" for v in result.views)
    if not_selected:
        print(f"selection  {not_selected} similar views left out by diversity selection")
    worst = sorted((v for v in result.views if v.status == "used"), key=lambda v: -v.rmse_px)[:3]
    if worst:
        print("worst      " + ", ".join(f"{v.label} {v.rmse_px:.2f} px" for v in worst))
    for issue in result.health:
        print(f"{issue['severity']:<10} {issue['code']}: {issue['message']}")
