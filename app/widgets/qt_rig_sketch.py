"""A top and a side sketch of the car with its GNSS antenna and cameras, from the rig's lever arms and yaw/pitch.

Vehicle frame (CONVENTIONS.md, ISO 8855): x forward, y left, z up, origin at the antenna. The top view draws x
to the right of the sketch and y up; the side view x to the right and z up. Each camera is a dot at its lever
arm with a line along its optical axis (yaw turns it to the right, pitch tilts it up).
"""
from __future__ import annotations

import math

from PySide6.QtCore import QPointF, QRectF, Qt
from PySide6.QtGui import QBrush, QColor, QFont, QPainter, QPen
from PySide6.QtWidgets import QSizePolicy, QWidget

CAR_LENGTH_M = 4.7   # a mid-size car, drawn for scale around the cameras and the antenna
CAR_WIDTH_M = 1.9
CAR_HEIGHT_M = 1.45
ANTENNA_BEHIND_NOSE_M = 2.2   # where a roof antenna usually sits, for drawing the body around it
AXIS_LENGTH_M = 0.9
CAMERA_COLOURS = ((45, 108, 223), (220, 90, 30), (20, 150, 60), (160, 60, 190), (200, 40, 90), (90, 90, 90))


class QtRigSketch(QWidget):
    """Draws `cameras`: a list of (name, lever_arm_m (x, y, z), yaw_deg, pitch_deg)."""

    def __init__(self, parent=None):
        super().__init__(parent)
        self.cameras: list[tuple[str, tuple[float, float, float], float, float]] = []
        self.setMinimumSize(360, 200)
        self.setSizePolicy(QSizePolicy.Policy.Expanding, QSizePolicy.Policy.Expanding)

    def set_cameras(self, cameras) -> None:
        self.cameras = list(cameras)
        self.update()

    def paintEvent(self, event) -> None:
        painter = QPainter(self)
        painter.setRenderHint(QPainter.RenderHint.Antialiasing)
        painter.fillRect(self.rect(), QColor(252, 252, 252))
        half = self.width() / 2.0
        self._view(painter, QRectF(0, 0, half, self.height()), "Top (x forward, y left)", top=True)
        self._view(painter, QRectF(half, 0, half, self.height()), "Side (x forward, z up)", top=False)
        painter.end()

    def _view(self, painter: QPainter, area: QRectF, title: str, top: bool) -> None:
        painter.setPen(QColor(60, 60, 60))
        font = QFont()
        font.setPointSize(9)
        painter.setFont(font)
        painter.drawText(area.adjusted(6, 4, -6, 0), Qt.AlignmentFlag.AlignTop | Qt.AlignmentFlag.AlignLeft, title)
        xs = [0.0, -ANTENNA_BEHIND_NOSE_M, CAR_LENGTH_M - ANTENNA_BEHIND_NOSE_M] + [c[1][0] for c in self.cameras]
        second = [(c[1][1] if top else c[1][2]) for c in self.cameras]
        if top:
            ys = [-CAR_WIDTH_M / 2, CAR_WIDTH_M / 2] + second
        else:
            ys = [0.05, -CAR_HEIGHT_M - 0.05] + second
        span_x = max(xs) - min(xs) + 2 * AXIS_LENGTH_M
        span_y = max(ys) - min(ys) + 2 * AXIS_LENGTH_M
        inner = area.adjusted(10, 22, -10, -10)
        scale = min(inner.width() / span_x, inner.height() / span_y)
        cx = (max(xs) + min(xs)) / 2.0
        cy = (max(ys) + min(ys)) / 2.0

        def to_screen(x: float, y: float) -> QPointF:
            return QPointF(inner.center().x() + (x - cx) * scale, inner.center().y() - (y - cy) * scale)

        # the car body, the antenna at the origin
        nose = CAR_LENGTH_M - ANTENNA_BEHIND_NOSE_M
        if top:
            body = QRectF(to_screen(-ANTENNA_BEHIND_NOSE_M, CAR_WIDTH_M / 2), to_screen(nose, -CAR_WIDTH_M / 2))
        else:
            body = QRectF(to_screen(-ANTENNA_BEHIND_NOSE_M, 0.0), to_screen(nose, -CAR_HEIGHT_M))
        painter.setPen(QPen(QColor(150, 150, 150), 1.5))
        painter.setBrush(QBrush(QColor(230, 232, 236)))
        painter.drawRoundedRect(body.normalized(), 8, 8)
        antenna = to_screen(0.0, 0.0)
        painter.setPen(QPen(QColor(0, 0, 0), 1.5))
        painter.setBrush(QBrush(QColor(255, 200, 0)))
        painter.drawEllipse(antenna, 5, 5)
        painter.drawText(antenna + QPointF(7, -6), "GNSS")
        for index, (name, lever, yaw, pitch) in enumerate(self.cameras):
            colour = QColor(*CAMERA_COLOURS[index % len(CAMERA_COLOURS)])
            x, y, z = lever
            point = to_screen(x, y if top else z)
            if top:  # yaw turns the axis to the right, i.e. towards -y
                dx, dy = math.cos(math.radians(yaw)), -math.sin(math.radians(yaw))
            else:
                dx, dy = math.cos(math.radians(pitch)), math.sin(math.radians(pitch))
            tip = to_screen(x + AXIS_LENGTH_M * dx, (y if top else z) + AXIS_LENGTH_M * dy)
            painter.setPen(QPen(colour, 2.0))
            painter.drawLine(point, tip)
            painter.setBrush(QBrush(colour))
            painter.drawEllipse(point, 4, 4)
            painter.drawText(point + QPointF(6, 14), name)
