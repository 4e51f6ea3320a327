"""What the tutor's words are: the JSGF reader (``jsgf``), the grammar (``grammar``), how names
and words are spelled (``names``, the one name normaliser), the relation table (``relations``,
the one reader of relations.tsv), pronunciations (``pronunciation``: dictionary, espeak-ng,
letter rules) and how alike two names sound (``phonetics``). Both speech engines and the
intent parser take their language from here; nothing in it listens, decides or stores.
"""
