"""`georig calibrate IMAGE_OR_FOLDER_OR_VIDEO... --board COLSxROWS --square METRES -o CALIB.json`."""
from __future__ import annotations

import argparse

from core.calibration.defaults import DEFAULT_MAX_VIEWS, DEFAULT_VIDEO_SAMPLE_FPS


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
    parser.add_argument("--max-views", type=int, default=DEFAULT_MAX_VIEWS,
                        help=f"views kept by diversity selection for the final solve ({DEFAULT_MAX_VIEWS})")
    parser.add_argument("--sample-fps", type=float, default=DEFAULT_VIDEO_SAMPLE_FPS,
                        help=f"candidate frames per second of video ({DEFAULT_VIDEO_SAMPLE_FPS:g}: every frame of a "
                             "30 fps camera; the board is tracked through every frame either way); fewer is faster "
                             "and less accurate (10: about 1.3x faster, the error about 1.5x larger); 0 = every frame")
    parser.add_argument("--spec-sheet", nargs=5, type=float, metavar=("FOCAL_MM", "SENSOR_W_MM", "SENSOR_H_MM",
                                                                       "WIDTH_PX", "HEIGHT_PX"),
                        help="no images: K from the data sheet (seed 003 eq. 16), no distortion, flagged as such")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    parser.set_defaults(run=run, outputs={"output": "file", "preview": "folder", "export_opencv": "file",
                                          "export_colmap": "file", "export_metashape": "file"},
                        ranges={"square": "positive", "max_views": (3, None), "sample_fps": "not_negative",
                                "spec_sheet": "positive"})


def run(args) -> int:
    from cli.terminal import report, terminal_progress
    from core.workflows.calibrate import CalibrateOptions, run_calibrate

    options = CalibrateOptions(
        sources=tuple(args.sources), output=args.output, board=args.board, square=args.square, model=args.model,
        preview=args.preview, export_opencv=args.export_opencv, export_colmap=args.export_colmap,
        export_metashape=args.export_metashape, max_views=args.max_views, sample_fps=args.sample_fps,
        spec_sheet=tuple(args.spec_sheet) if args.spec_sheet is not None else None)
    with terminal_progress(quiet=args.quiet) as progress:
        result = run_calibrate(options, progress)
    report(result)
    return 0
