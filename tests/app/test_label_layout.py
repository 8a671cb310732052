"""GCP labels on an image: a pile near the horizon and a point in the corner get labels that neither overlap
each other nor leave the image (`app.models.label_layout`, Qt-free)."""


def test_labels_neither_overlap_nor_leave_the_image():
    from app.models.label_layout import place_labels

    points = [(100.0 + 3 * i, 50.0) for i in range(6)] + [(635.0, 5.0)]   # a pile near the horizon, a corner
    sizes = [(60.0, 14.0)] * len(points)
    corners = place_labels(points, sizes, (640, 480), clearance=9.0)
    rects = [(x, y, w, h) for (x, y), (w, h) in zip(corners, sizes)]
    for i, a in enumerate(rects):
        assert 0 <= a[0] and a[0] + a[2] <= 640 and 0 <= a[1] and a[1] + a[3] <= 480
        for b in rects[i + 1:]:
            assert a[0] + a[2] <= b[0] or b[0] + b[2] <= a[0] or a[1] + a[3] <= b[1] or b[1] + b[3] <= a[1]
