"""tts: the agent's replies, spoken (pyttsx3), written to WAV files, or printed."""

from kille_voice.tts.speaker import PrintSpeaker, SilentSpeaker, Speaker, open_speaker

__all__ = ["Speaker", "PrintSpeaker", "SilentSpeaker", "open_speaker", "Pyttsx3Speaker",
           "WavFileSink"]


def __getattr__(name):
    # Import lazily so "import kille_voice.tts" does not load pyttsx3 or look for espeak-ng.
    if name == "Pyttsx3Speaker":
        from kille_voice.tts.pyttsx3_speaker import Pyttsx3Speaker
        return Pyttsx3Speaker
    if name == "WavFileSink":
        from kille_voice.tts.wav_sink import WavFileSink
        return WavFileSink
    raise AttributeError(name)
