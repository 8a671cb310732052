"""The records the core's files carry, each with its one reader and writer.

- `marks`: `Mark(image, point_id, u, v, line)` and the marks CSV `image,id,u,v`.
- `frames_csv`: the export's `frames.csv` (columns, the row type `FrameRecord`, read and write).
- `survey_points`: surveyed points (GCPs and check points) with their heights made ellipsoidal.
- `csv_rows`: line-numbered CSV reading shared by these readers.
"""
