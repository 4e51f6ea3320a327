"""nlu: what the tutor meant.

parse.IntentParser turns text into an Intent: grammar sentences by their tags, other text by
a classifier trained at start from the grammar's templates and grammars/paraphrases.txt
(model.py, with an out-of-domain class) plus a template fit that finds the slots (align.py;
templates.py reads both sources); doubt.py refuses a change of knowledge whose sentence is
not a command ("don't forget your lunch box"). suggest turns a sentence with typos into the grammar
sentence it was meant to be. names finds object names in noun phrases. The grammar, the name
spelling and the pronunciations it reads with are in kille_voice.language.
"""
