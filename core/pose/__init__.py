"""Control points: GCP files (marks and frames.csv: `core.records`), PnP exterior orientation with blunder detection, rig calibration.

- `gcps`: surveyed control points (`id,easting,northing,height` or `id,lat,lon,height`) -> `GcpSet`.
- `pnp`: one image's pose from its marks (`solve_image_pose`, fast enough for the GUI to call live).
- `batch`: every image of a marks file (`solve_poses`) and the per-point health table (`point_health`).
- `poses_io`: the `georig-poses` JSON file.
- `rig_solve`: boresight, lever arm and clock offset of each rig camera from marks in exported frames
  (`solve_rig` for a whole rig, `solve_rig_camera` for one camera).
"""
