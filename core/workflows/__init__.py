"""One Qt-free function per user operation: what `georig <command>` and the app's jobs both call.

Each module has an options dataclass (`XOptions`: what the user chose, plain values and paths), a function
`run_x(options, progress=None, cancel=None) -> XResult` and a result (`XResult`, a `WorkflowResult`: the data,
the report lines and the one-line summary). The CLI maps argparse onto the options and prints the lines and the
summary; the app maps its project onto the same options and runs the function on a worker thread. A rule that
both shells need (which CRS, how a manual start is read, how marks become observations, the result text) lives
here or below, never in a shell.

| module | operation |
| --- | --- |
| `calibrate` | intrinsic calibration from boards (or a spec sheet) |
| `trajectory` | read and summarise a GNSS trajectory, write a clean CSV |
| `sync` | each clip's clock offset from the car's telemetry |
| `export` | geotagged JPEGs and sidecars (`export_clip_unit`: one clip x camera, the unit a cluster runs) |
| `pnp` | exterior orientation of marked images |
| `rig` | boresight, lever arm and clock offset of the rig cameras |
| `measure` | points from marks in exported frames |
| `accuracy` | check points or leave-one-out against the survey |
| `budget` | the error budget of a planned survey |
| `demo` | the embedded demo, end to end |

Modules import their heavy dependencies inside the functions, so importing an options class is free.
"""
