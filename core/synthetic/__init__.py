"""Synthetic data with exact truth, for the tests, the benchmarks and the demo: one site, one drive model.

- `site`: where everything is (`SITE`: UTM 17N near Columbus, Ohio), when a drive starts, and the default
  pinhole / fisheye cameras;
- `drive`: the one drive model (`DriveOptions`: speed, a smooth turn, a grade, a stop; presets in `DRIVES`),
  integrated in the site's CRS by `make_drive`, the TeslaCam-like rig, frame times (steady or Tesla-like VFR),
  and the rendered dataset (`write_drive_dataset`: .pos, clips, calibration, rig, GCPs, truth) behind the
  export tests and the demo;
- `scenes`: PnP scenes, and the rig-solve scene: a drive of the model with mis-mounted cameras, surveyed
  points and marks;
- `measure_drive`: the model's straight drive past points, with errors drawn from a stated `ErrorModel`
  (measure, accuracy);
- `targets`: the model's straight drive past rendered checker targets (mark propagation);
- `checkerboard`: rendered calibration boards and videos;
- `independent`: vehicle / camera axes and lens projection built apart from the solvers' code; every true pose
  and pixel here is built with it.
The Tesla SEI simulator (`core.tesla.synthetic`) drives the same `DriveOptions` but integrates them on the
WGS84 ellipsoid with pyproj.Geod, on purpose apart from `make_drive`'s projected integration: the sync it tests
works in a projected frame, so a truth built there would share that frame's conventions.
"""
