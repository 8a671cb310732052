"""Synthetic data with exact truth, for the tests, the benchmarks and the demo (one package).

- `drive`: the analytic drive model (site, path, rig, GNSS epochs, rendered clips) behind the export tests and
  the demo;
- `scenes`: PnP scenes and the rig-solve drive with misaligned cameras, surveyed points and marks;
- `measure_drive`: a straight drive past points with errors drawn from a stated `ErrorModel` (measure, accuracy);
- `checkerboard`: rendered calibration boards and videos;
- `independent`: vehicle / camera axes and lens projection built apart from the solvers' code, for the truth.
The Tesla SEI simulator (`core.tesla.synthetic`) integrates its track with pyproj.Geod, on purpose independent
of everything here.
"""
