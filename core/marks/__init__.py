"""Mark propagation: from one seed mark per point, the point's marks in the other exported frames.

- `corner`: sub-pixel X-corner (saddle point) refinement with its own 1-sigma;
- `template`: a template from one frame warped into another through a plane (NCC search);
- `with_coordinates`: points with known coordinates (GCPs, check points): predict, search, refine;
- `tracking`: points without coordinates: Lucas-Kanade through the video, checked against the rays so far;
- `propagate`: the entry point `propagate_marks()` and the output file (`records`).
"""
