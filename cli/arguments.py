"""Command-line arguments that several commands share, so that each is spelled and explained once."""
from __future__ import annotations

# The names of core.geo.geoid.VERTICAL_DATUMS (not imported: `georig --help` must not pay for NumPy;
# tests/core/test_cli_arguments.py checks they agree).
VERTICAL_DATUM_CHOICES = ("ellipsoid", "egm96", "egm2008")


def add_points_datum(parser, flag: str, what: str) -> None:
    """`flag` (e.g. --gcp-datum): the vertical datum of the heights in a surveyed-points file."""
    parser.add_argument(flag, choices=VERTICAL_DATUM_CHOICES, metavar="{" + ",".join(VERTICAL_DATUM_CHOICES) + "}",
                        help=f"vertical datum of the {what}' heights (default WGS84 ellipsoidal, or the file's "
                             "vertical_datum column); converted to ellipsoidal on reading")
