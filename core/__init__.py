"""Georig's headless core: numpy, scipy, OpenCV, pyproj, PyAV, exiv2 (pyexiv2). Never Qt.

Everything the CLI (`cli/`) and the desktop app (`app/`) do is a call into this package.
"""
