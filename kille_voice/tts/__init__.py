"""tts: the agent's replies, spoken (pyttsx3), written to WAV files, or printed.

This package opens speakers (``open_speaker``); the modules under it each hold one kind
and import only ``speaker`` (the protocol and the base), so none imports another
back. Importing it does not load pyttsx3 or PortAudio or look for espeak-ng: those are
imported, or looked for, when a speaker of that kind is opened. Tried and dropped: a
module ``__getattr__`` that imported the speaker modules on first use, with
``open_speaker`` in ``speaker.py`` importing them inside the function, which made
``speaker`` and the speakers depend on each other in a circle.
"""

from __future__ import annotations

from pathlib import Path
from typing import Callable

from kille_voice.errors import AudioError
from kille_voice.tts.pyttsx3_speaker import Pyttsx3Speaker
from kille_voice.tts.speaker import PrintSpeaker, SilentSpeaker, Speaker
from kille_voice.tts.wav_sink import WavFileSink

__all__ = ["Speaker", "PrintSpeaker", "SilentSpeaker", "open_speaker", "Pyttsx3Speaker",
           "WavFileSink"]


def open_speaker(spec: str = "auto", notice: Callable[[str], None] | None = None) -> Speaker:
    """A speaker from a spec: "auto" | "pyttsx3" (or "speakers") | "print" | "none" | "wav:DIR".

    "auto" tries pyttsx3 and falls back to printing, telling ``notice`` why, because a
    machine without speakers must still be usable.
    """
    if spec == "print":
        return PrintSpeaker()
    if spec == "none":
        return SilentSpeaker()
    if spec.startswith("wav:"):
        return WavFileSink(Path(spec[4:]))
    if spec == "speakers":               # run --speak speakers: the loudspeakers or an error
        spec = "pyttsx3"
    if spec in ("auto", "pyttsx3"):
        try:
            return Pyttsx3Speaker()
        except AudioError as exc:
            if spec == "pyttsx3":
                raise
            if notice is not None:
                notice(f"{exc} Replies are printed instead.")
            return PrintSpeaker()
    raise AudioError(f"Unknown speaker {spec!r}; use auto, speakers, print, none or wav:DIR.")
