"""Which camera a live session uses: the one asked for by name, or the best one found."""

from __future__ import annotations

from typing import Callable

from kille_voice.errors import KilleError
from kille_voice.sources import CameraSource, open_source

CAMERA_FALLBACKS = ("kinect", "webcam", "synthetic")


def choose_camera(asked: str | None, notice: Callable[[str], None],
                  opener: Callable[[str], CameraSource] | None = None) -> str:
    """The camera spec to use.

    Asked for by name (kinect, webcam, a recording): that one, or one sentence (exit
    status 2). ``auto`` (or nothing): kinect -> webcam -> the rendered scene, and when
    it is not the Kinect the tutor hears why (through ``notice``) and how to drive the
    rendered one.
    """
    opener = opener or open_source
    if asked and asked.strip().lower() != "auto":
        kind = asked.split(":")[0].lower()
        if kind not in ("kinect", "webcam"):
            with opener(asked):        # FrameError/KilleError: one sentence, exit 2
                pass
            return asked
        try:
            with opener(asked) as source:
                if source.read() is None:
                    raise KilleError(f"the {kind} opened but sent no picture")
        except KilleError as exc:
            reason = str(exc).rstrip(".")
            raise KilleError(f"{reason[:1].upper()}{reason[1:]}, so --camera {asked} "
                             "cannot be used (--camera auto falls back to the next "
                             "camera, and in the end to a rendered scene).") from None
        return asked
    reasons = []
    for spec in CAMERA_FALLBACKS:
        if spec == "synthetic":
            break
        try:
            with opener(spec) as source:
                if source.read() is not None:
                    if reasons:
                        why = "; ".join(reasons)
                        notice(f"{why[:1].upper()}{why[1:]}. So the camera is the "
                               f"{spec} ({source.name}).")
                    return spec
                reasons.append(f"the {spec} sent no picture")
        except KilleError as exc:
            reasons.append(str(exc).rstrip("."))
    why = "; ".join(reasons)
    notice(f"{why[:1].upper()}{why[1:]}. So the camera shows a rendered scene, "
           "which you can change: type :help.")
    return "synthetic"
