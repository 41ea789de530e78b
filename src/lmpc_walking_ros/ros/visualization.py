"""The visualisation topics of the walking pattern generator (``preview/com_path``,
``preview/zmp_path``, ``support_polygons``, ``reference_markers``): the walking loop's last
good window and the last references out, published on their own timer (off the control
path)."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from ..loop.inout import References
from ..loop.walking_loop import WalkingLoop
from . import conversions as cv
from . import interface as io


def publish_visualization(pubs: Mapping[str, Any], loop: WalkingLoop, frame: str,
                          latest: References | None) -> None:
    """The preview paths (if finite) and support polygons of the loop's last good window, and
    the markers of ``latest`` (the last references out, if any), in ``frame``."""
    preview = loop.preview()
    if preview is None:
        return
    if preview.finite:
        z = loop.engine.params.lip.com_height
        pubs[io.COM_PATH.name].publish(cv.path_cdr(preview.stamps_ns, preview.com, z, frame))
        pubs[io.ZMP_PATH.name].publish(cv.path_cdr(preview.stamps_ns, preview.zmp, 0.0, frame))
    pubs[io.SUPPORT_POLYGONS.name].publish(cv.support_markers(
        preview.schedule, preview.window_stamp_ns, frame, preview.edges, span=preview.span))
    if latest is not None:
        params = loop.engine.params
        pubs[io.REFERENCE_MARKERS.name].publish(cv.reference_markers(
            latest.zmp_stamp_ns, frame, latest.states[0, 0], params.lip.com_height, latest.zmp,
            None if latest.feet is None else latest.feet[0, 0], params.foot))
