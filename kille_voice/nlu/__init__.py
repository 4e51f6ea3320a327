"""nlu: what the tutor meant.

parse.IntentParser turns text into an Intent (grammar sentences by their tags, free text by
patterns and spaCy noun phrases); names finds object names in noun phrases; phonetics says
how names sound (pronunciations for the recognisers, sound-alike warnings for the dialogue).
"""
