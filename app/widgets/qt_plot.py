"""A pyqtgraph plot whose title wraps to the width the plot has, and whose pixel and degree axes stay in px and deg.

pyqtgraph draws a plot's title on one line and makes that line the plot's minimum width: in a narrow pane (the
survey's sync plot, the calibration's per-view chart at 1366x768) the plot then grew past the pane's edge, its
right part (the title's end, the last time ticks, the bars) cut off. Here the title wraps instead, and its row
grows to the lines it needs.
"""
from __future__ import annotations

import pyqtgraph as pg

TITLE_MARGIN_PX = 12       # kept free on each side of a wrapped title
TITLE_ROW_MIN_PX = 30      # pyqtgraph's own height of the title row
SI_UNITS = {"m", "s", "m/s"}   # axes that may say km or ms; px and deg never get a prefix ("mpx" reads as megapixels)


class QtPlotWidget(pg.PlotWidget):
    """`pg.PlotWidget` with a title that wraps to the viewport's width (same arguments), and axis units that keep
    their name: pyqtgraph's automatic SI prefix turned an RMSE of 0.08 px into "80 mpx"."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        for side in ("left", "right"):   # tick labels set later widen an axis: the title's room shrinks
            self.plotItem.getAxis(side).geometryChanged.connect(self._fit_title)

    def setLabel(self, axis: str, text=None, units=None, unitPrefix=None, **args) -> None:
        self.plotItem.setLabel(axis, text, units, unitPrefix, **args)
        self.plotItem.getAxis(axis).enableAutoSIPrefix(units in SI_UNITS)

    def setTitle(self, title=None, **args) -> None:
        self.plotItem.setTitle(title, **args)
        self._fit_title()

    def resizeEvent(self, event) -> None:
        self._fit_title()
        super().resizeEvent(event)

    def _fit_title(self) -> None:
        label = getattr(self.plotItem, "titleLabel", None)
        if label is None or not label.isVisible():
            return
        text = label.item
        text.setTextWidth(-1)   # the title's natural one-line width
        beside = sum(axis.width() for axis in (self.plotItem.getAxis("left"), self.plotItem.getAxis("right"))
                     if axis.isVisible())   # the title sits over the view box, between the axes
        room = max(self.viewport().width() - beside - 2 * TITLE_MARGIN_PX, 80)
        if text.boundingRect().width() > room:
            text.setTextWidth(room)
        label.updateMin()
        height = max(TITLE_ROW_MIN_PX, int(text.boundingRect().height()) + 4)
        label.setMaximumHeight(height)
        self.plotItem.layout.setRowFixedHeight(0, height)
        label.resizeEvent(None)
        if self.centralWidget is not None:   # only a resize re-applies the view's size: shrink to it now
            self.centralWidget.setGeometry(self.range)
