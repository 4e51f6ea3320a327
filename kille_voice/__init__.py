"""kille-voice: teach a computer objects and spatial relations by showing and talking.

The pipeline, one package per stage:
audio -> asr -> nlu -> dialogue -> perception / knowledge -> tts.
"""

__version__ = "0.1.0"
