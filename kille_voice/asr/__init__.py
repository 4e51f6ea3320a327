"""asr: speech to text, a sentence of the grammar or nothing.

engine is the interface both recognisers share (``SpeechEngine``, ``EngineBase``, the
rejection reasons); factory chooses one (``open_engine``: Vosk or PocketSphinx, with which
model). sphinx_engine and vosk_engine are the recognisers, adapt fits PocketSphinx to a
tutor's voice, confidence turns decoder scores into bands, models downloads and checks
models, enroll records the adaptation sentences, display spells results for a terminal and
commands holds the `transcribe` and `models` commands. The grammar and pronunciations they
decode with are in kille_voice.language. Imports run one way: factory -> engines -> engine.
"""
