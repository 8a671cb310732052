"""A frame viewer for pixel-precise work: smooth zoom about the cursor, pan, and image <-> pixel coordinates.

Pixel coordinates follow OpenCV (CONVENTIONS.md): (0, 0) is the centre of the top-left pixel, so the scene
point of pixel (u, v) is (u + 0.5, v + 0.5) (a QGraphicsPixmapItem's pixel i covers scene [i, i + 1)).
Wheel: zoom about the cursor. Middle or right drag, or a left drag on empty image with Shift: pan.
"""
from __future__ import annotations

import numpy as np
from PySide6.QtCore import QPointF, QRectF, Qt, Signal
from PySide6.QtGui import QImage, QPainter, QPixmap, QWheelEvent
from PySide6.QtWidgets import QGraphicsItem, QGraphicsPixmapItem, QGraphicsScene, QGraphicsView

ZOOM_STEP = 1.0015  # per wheel-angle unit (120 per notch): about 20 % per notch, smooth on touchpads
MAX_ZOOM = 64.0


def qimage_from_array(image: np.ndarray) -> QImage:
    """A deep-copied QImage of an HxW gray or HxWx3 BGR uint8 array."""
    array = np.ascontiguousarray(image)
    if array.ndim == 2:
        h, w = array.shape
        return QImage(array.data, w, h, array.strides[0], QImage.Format.Format_Grayscale8).copy()
    h, w = array.shape[:2]
    return QImage(array.data, w, h, array.strides[0], QImage.Format.Format_BGR888).copy()


def scene_from_pixel(u: float, v: float) -> QPointF:
    return QPointF(u + 0.5, v + 0.5)


def pixel_from_scene(point: QPointF) -> tuple[float, float]:
    return point.x() - 0.5, point.y() - 0.5


class QtImageView(QGraphicsView):
    """Shows one image; emits `pixel_clicked(u, v)` for a plain left click on the image (not a drag)."""

    pixel_clicked = Signal(float, float)
    pixel_hovered = Signal(float, float)
    zoomed = Signal(float)   # screen pixels per image pixel, after a zoom or a fit

    def __init__(self, parent=None):
        super().__init__(parent)
        self.setScene(QGraphicsScene(self))
        self.setRenderHints(QPainter.RenderHint.Antialiasing | QPainter.RenderHint.SmoothPixmapTransform)
        self.setTransformationAnchor(QGraphicsView.ViewportAnchor.AnchorUnderMouse)
        self.setResizeAnchor(QGraphicsView.ViewportAnchor.AnchorViewCenter)
        self.setDragMode(QGraphicsView.DragMode.NoDrag)
        self.setMouseTracking(True)
        self.setBackgroundBrush(Qt.GlobalColor.darkGray)
        self.pixmap_item = QGraphicsPixmapItem()
        self.pixmap_item.setTransformationMode(Qt.TransformationMode.FastTransformation)  # crisp pixels zoomed in
        self.scene().addItem(self.pixmap_item)
        self._pan_start = None
        self._press_pos = None
        self._fitted = True

    # --- content ------------------------------------------------------------------------------------------
    def set_image(self, image: np.ndarray | QImage | None) -> None:
        if image is None:
            self.pixmap_item.setPixmap(QPixmap())
            return
        qimage = image if isinstance(image, QImage) else qimage_from_array(image)
        first = self.pixmap_item.pixmap().isNull() or self.pixmap_item.pixmap().size() != qimage.size()
        self.pixmap_item.setPixmap(QPixmap.fromImage(qimage))
        self.scene().setSceneRect(QRectF(0, 0, qimage.width(), qimage.height()))
        if first:
            self.fit()

    def image_size(self) -> tuple[int, int]:
        pixmap = self.pixmap_item.pixmap()
        return pixmap.width(), pixmap.height()

    def fit(self) -> None:
        if not self.pixmap_item.pixmap().isNull():
            self.fitInView(self.pixmap_item, Qt.AspectRatioMode.KeepAspectRatio)
            self._fitted = True
            self.zoomed.emit(self.zoom_factor())

    def zoom_factor(self) -> float:
        return self.transform().m11()

    def zoom_to(self, u: float, v: float, factor: float) -> None:
        """Centre pixel (u, v) at `factor` screen pixels per image pixel."""
        self.resetTransform()
        self.scale(factor, factor)
        self.centerOn(scene_from_pixel(u, v))
        self._fitted = False
        self.zoomed.emit(self.zoom_factor())

    # --- interaction --------------------------------------------------------------------------------------
    def wheelEvent(self, event: QWheelEvent) -> None:
        factor = ZOOM_STEP ** event.angleDelta().y()
        current = self.zoom_factor()
        factor = max(min(factor, MAX_ZOOM / current), 0.05 / current)
        self.scale(factor, factor)
        self._fitted = False
        self.zoomed.emit(self.zoom_factor())

    def mousePressEvent(self, event) -> None:
        pan = event.button() in (Qt.MouseButton.MiddleButton, Qt.MouseButton.RightButton) or (
            event.button() == Qt.MouseButton.LeftButton
            and event.modifiers() & Qt.KeyboardModifier.ShiftModifier)
        if pan:
            self._pan_start = event.position()
            self.setCursor(Qt.CursorShape.ClosedHandCursor)
            event.accept()
            return
        self._press_pos = event.position()
        super().mousePressEvent(event)

    def mouseMoveEvent(self, event) -> None:
        if self._pan_start is not None:
            delta = event.position() - self._pan_start
            self._pan_start = event.position()
            self.horizontalScrollBar().setValue(self.horizontalScrollBar().value() - int(delta.x()))
            self.verticalScrollBar().setValue(self.verticalScrollBar().value() - int(delta.y()))
            event.accept()
            return
        u, v = pixel_from_scene(self.mapToScene(event.position().toPoint()))
        self.pixel_hovered.emit(u, v)
        super().mouseMoveEvent(event)

    def mouseReleaseEvent(self, event) -> None:
        if self._pan_start is not None:
            self._pan_start = None
            self.unsetCursor()
            event.accept()
            return
        super().mouseReleaseEvent(event)
        pressed, self._press_pos = self._press_pos, None
        if event.button() != Qt.MouseButton.LeftButton or pressed is None:
            return
        if (event.position() - pressed).manhattanLength() > 3:
            return  # a drag (of a mark, say), not a click
        item = self.itemAt(event.position().toPoint())
        if item is not None and item.flags() & QGraphicsItem.GraphicsItemFlag.ItemIsSelectable:
            return  # a click on a mark selects it; it does not place a new one
        scene = self.mapToScene(event.position().toPoint())
        w, h = self.image_size()
        if 0 <= scene.x() < w and 0 <= scene.y() < h:
            u, v = pixel_from_scene(scene)
            self.pixel_clicked.emit(u, v)

    def resizeEvent(self, event) -> None:
        super().resizeEvent(event)
        if self._fitted:
            self.fit()
