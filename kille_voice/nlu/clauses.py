"""Typed text in clauses: the command is one clause, the rest a remark to someone else.

A busy tutor types the command and an aside in one line: "Forget the car. Leo took it in the
bath.", "It's called a hairbrush — Mia, stop pulling her hair!", "This is a — Leo, sit DOWN —
this is a juice box.", "The rattle is near the paint can, don't worry, the lid's on." Read as
one sentence, the aside becomes part of a name or spoils the fit. ``IntentParser.explain``
therefore reads the whole text first (a grammar sentence is taken at once) and, where the
text has clause boundaries, reads each clause on its own:

1. the text is split into clauses at sentence punctuation (. ! ? ; and an ellipsis), at
   dashes (a spaced hyphen, an en or em dash, "--") and at brackets (``split_clauses``); a
   bracketed aside is a clause of its own and the words around it stay one ("The apple
   (wax, nineteenth-century) sits close to the banana": writer I), also where the text is
   read whole;
2. a clause with commas is read whole; only where that gives no reading, or where one of
   its comma-separated parts reads the same intent more surely ("the rattle is near the
   paint can" out of "..., don't worry, the lid's on"), are the parts read
   (``split_commas``). A comma inside a command ("when I said train, I meant toy train")
   is thus kept;
3. the readings of the clauses are combined (``combine``): clauses that read nothing are
   remarks; the same command said twice agrees ("I said bottle — Leo, give me that — I
   said bottle"); a clause that only says again the new name of a merge or a rename echoes
   it ("Can you call the rattle a shaker? Hang on, yeah, a shaker."). Two clauses that change knowledge
   differently are not guessed between: the text is refused (the dialogue asks again),
   unless one is sure (``ParserSettings.part_changing_floor``) and the other is not.
   Otherwise a command that changes knowledge wins over readings that do not (the aside
   "No, not for you" after "That's a banana" is no denial of the lesson), and among those
   the surest wins;
4. no clause read at all: the whole text's reading stands ("this is a... spanner").

Every clause goes through the same reading as a whole sentence, so the doubt rules
(``doubt.py``: a remark must not become part of a name, a negated command is none, ...) hold
per clause.

Also: a comma-separated part that is one word naming a person other than the agent ("Mia",
"Leo", "Daddy") makes its clause a remark to that person ("It's called sharing, Mia, we've
talked about this"); a change read from one comma part alone must reach
``ParserSettings.part_changing_floor`` (0.8), since where the command ends is a guess there
(a run of one part and one-word parts, "When I said I was tired, er", counts as alone).
A text of more than 6 clauses, or a clause of more than 6 parts, is read whole.

A noun's "'s" before a preposition is read as "is" ("Okay, the apple's in front of the
shoebox", ``parse._spelled_out``); a possessive ("the cup's handle") stays. So is any
word's "'s" before "called" or "named" ("this one's called a drip stand"), and typed chat's
"pls", "plz" and "abt" are "please" and "about" (writer J, tuned on: 77.1% -> 85.4% with
the relation "on the right-hand side of", ``parse.relation_variants``).

Measured with ``kille-voice bench nlu --heldout`` on a folder of links to writers A-H and on
tests/data/nlu_dev.tsv, all of them tuned on (the rules were written from G and H's
misses), so these are not generalisation figures: intent+slots G 52.2% -> 95.7%, H 61.7% ->
78.7%, E 84.4% -> 93.3%, C 76.5% -> 79.4%, B 91.2% -> 94.1%, F 84.8% -> 87.0%, A, D and
dev unchanged;
harmful readings 1 -> 0 (H's "This is a proper cup of tea, cheers, love", now a judgement
in doubt.py). Without spaCy (``--nlp rules``): G 47.8% -> 95.7%, H 53.2% -> 78.7%, E 82.2%
-> 93.3%, harmful 1 -> 0.

Tried and dropped (on tests/data/nlu_dev.tsv and writers A-H of tests/data/nlu_heldout/):
- reading every comma-separated part always: the parts "right", "you know", "sorry" became
  correct, knowledge and relabel readings of whole sentences (E's "..., you know." read as
  knowledge 9 times), and "It's called sharing, Mia, ..." a lesson: parts are read only
  where the clause reads nothing, and then only runs of parts that name something, or where
  a part reads the clause's intent more surely and names something;
- the longest run of parts that reads, alone: "Here's the toy train, hang on" read "toy
  train hang"; all runs are combined instead, where the sure single part wins and the
  merge "When I said level, I meant spirit level" keeps "I meant spirit level" as its echo;
- any change that repeats some of a fuller change's names counted as its echo: "Forget the
  book. Call the book a novel." became the rename; only a learn or relabel of a merge's or a
  rename's new name is an echo now;
- refusing every pair of different changes: "When I said cap I meant cup — sorry, the baby
  was crying." was refused for the doubtful relabel "crying" (0.79) beside the grammar's
  merge; a change under the part floor beside a sure one is a remark (and doubt.py now
  refuses the progressive "was crying");
- the clause readings over the whole text's always: "Right, I'll leave you to it. Cheerio."
  read as correct (0.41, from "right") instead of the whole text's goodbye; where no clause
  changes knowledge, the surer of the two is kept;
- a part floor of ``changing_floor`` (0.55): "Forget the manual, I could have that boiler
  apart in ten minutes" (0.71) and "As I said to the chap at the garage, it's the
  alternator, not the battery" (0.78) were read as changes. At 0.8 the right "Forget the
  torch, would you?" and "You can forget all about the multimeter, ..." are lost too while
  the name is unknown (x 0.75); a known name reads them.
Tried and dropped on writers I and J (tuned on, with A-H and dev kept where they were):
- a name slot taking the command words the fit skipped at the end of the sentence where
  spaCy's noun phrase has its head there ("a drip stand": "stand" is a word of "how do
  these stand", so taking it costs as much as skipping it): J 85.4% -> 89.6%, but F lost
  "call the cup a sippy cup" and "i said cap um cap", and without spaCy G's "When I said
  tidy your room, I meant the floor as well" became a relabel ("floor as well");
- only the intent's own fixed words costing inside its slots (so "stand", a word of
  where_these, may end a lesson's name): J 85.4% -> 89.6%, but B 94.1 -> 91.2%, E 93.3 ->
  91.1%, I 85.1 -> 83.0%, and a harmful reading of G without spaCy;
- paraphrase lines "said {object} not {any}" (J's "said kidney dish not cup") and
  "(identify | name) the (object | thing | item) (in front of you | ...)" (I's "Kindly
  identify the object in front of you"): each read its sentence, and each moved the
  classifier enough to lose another ("Which objects do you know, at this point in the
  cataloguing?" became a where_is, A's "its a remote control" went unread without spaCy);
  only "you (have recorded | recorded | wrote down) something i (never said | did not
  say)" was kept.
A change read from one comma part beside a remark (issue 13.1, rule 1;
``IntentParser._remark_beside``): where the chosen reading came from some comma parts of its
clause and a later part of that clause reads as nothing, the change is asked about, not
acted on: its confidence is capped at ``ParserSettings.arguable_confidence`` (0.75, under
the dialogue's 0.8) and ``Reading.asked`` says why ("this is a monorepo, look it up", "call
the box a crate, the boss wants it"). No remark: a part of filler, politeness, hesitation or
address words, one word, a part the reading used, the thing named again ("I said radio, a
radio"), a description of it (a part starting "which"/"whose", or with spaCy a past
participle: "..., a daguerreotype, mounted in its original case"), a part read as a command
or said to someone by name. Tuned on writers A-M and the dev split (the rule's shapes from
I, J and M: "It's called provenance research, and it takes years, I'm afraid.", "it's
called a monorepo, look it up", which doubt.py already refuses). Cost, right changes moved
under 0.8 (they still count right in the bench): 2 of A-M (G "Here's the toy train, hang
on, let me hold it still.", J "forget abt the gnome, its the kids ward's"), 0 of dev; K's
wrong "petri dish yaar, remembr it" reading ("dish") is asked too; without spaCy also I's
daguerreotype and K's right "petri dish". It catches no A-M or dev sentence, since the
harmful ones there were already 0: intent+slots A-J 90.34%, K-M 78.32%, dev 97.67%, before
and after; CPU per sentence the same (1.06-1.09 ms on A-J, load 1.5).
Tried and dropped (A-M and dev): the rule over every other clause of the text and every
part, with no exemptions, asked 28 right changes ("Forget the car. Leo took it in the
bath.", "Pardon me, I said a bottle.", "the, er, the banana"); within the chosen clause
with the filler words exempt, 14 (openers: "For the record, this is a snuff box", "No sir,
I said test tube"); later parts only, 4 (I's "mounted in its original case" and "which is
the term our catalogue uses", now descriptions). Refusing instead of asking would lose
these right changes, so the reading is only asked about. A remark in a clause of its own
("Forget the car. Leo took it in the bath.") is not covered: most of the 28 were such, and
the later clauses checked as well for free (model) readings only asked 10 right changes of
A-M (H's "..., I meant teacup. My mistake.", I's "...; the spelling matters for the
index.", J's "thats a sharps bin. bed 4 — two mins! — ..."), catching none.

Not done: a self-correction across clauses ("This is a kettle — no wait — this is a
teapot.") is refused as two different changes, not read as the second; a merge split by an
aside clause ("When I said box — hang on — I meant the juice box.") reads as the relabel.
"""

from __future__ import annotations

import re
from typing import Sequence

# Sentence punctuation (not a decimal point), dashes with space around them or long dashes
# anywhere, and brackets. A hyphen inside a word ("bye-bye") is no boundary.
_BOUNDARY = re.compile(r"(?<!\d)\.(?!\d)|[!?;…]|\s-+\s|--+|[—–]|[()\[\]{}]")
_BRACKETED = re.compile(r"\(([^()\[\]{}]*)\)|\[([^()\[\]{}]*)\]|\{([^()\[\]{}]*)\}")
_COMMA = re.compile(r"[,:]")
_HAS_WORD = re.compile(r"\w")


def split_clauses(text: str) -> list[str]:
    """The clauses of ``text`` with words in them, split at sentence punctuation, dashes
    and brackets; commas stay inside a clause. A bracketed aside is a clause of its own
    after the others, and the words around it stay one clause: "The apple (wax) sits near
    the box." is "The apple sits near the box." and "wax"."""
    text, asides = without_asides(text)
    return [c.strip() for piece in [text] + asides for c in _BOUNDARY.split(piece)
            if _HAS_WORD.search(c)]


def without_asides(text: str) -> tuple[str, list[str]]:
    """``text`` without its bracketed asides, and the asides: "The apple (wax) sits near
    the box." -> ("The apple   sits near the box.", ["wax"]). Innermost pairs first; an
    unpaired bracket (a list's "1)") stays."""
    asides: list[str] = []
    while True:
        found = _BRACKETED.search(text)
        if found is None:
            return text, asides
        asides.append(next(g for g in found.groups() if g is not None))
        text = text[:found.start()] + " " + text[found.end():]


def split_commas(clause: str) -> list[str]:
    """The comma-separated parts of one clause that have words in them."""
    return [p.strip() for p in _COMMA.split(clause) if _HAS_WORD.search(p)]


# Readings that only say a name: beside a merge or a rename, the new name said again.
NAMING = frozenset({"learn", "relabel"})


def agrees(reading, command) -> bool:
    """``reading`` says the same as ``command`` (both Intents), or only says again the new
    name of a merge or a rename ("a shaker" after "call the rattle a shaker"); "forget the
    book" beside "call the book a novel" is another command."""
    if reading.name == command.name and reading.slots == command.slots:
        return True
    return reading.name in NAMING and "target" in command.slots and \
        command.name not in NAMING and reading.slots == {"object": command.slots["target"]}


def combine(intents: Sequence, changing: frozenset[str], sure: float | None = None):
    """The command of a text whose clauses read as ``intents`` (None for a clause that read
    nothing): (the Intent, None), (None, why it was refused), or (None, None) when no clause
    read. Beside a change read at least ``sure``, a change read less surely is a remark
    ("When I said cap I meant cup — sorry, the baby was crying": "crying", 0.79)."""
    read = [i for i in intents if i is not None]
    if not read:
        return None, None
    changes = [i for i in read if i.name in changing]
    # A change that only says again the new name of a fuller one is its echo, however sure.
    changes = [i for i in changes if not any(
        i is not other and i.slots != other.slots and agrees(i, other) for other in changes)]
    if sure is not None and any(i.confidence >= sure for i in changes):
        changes = [i for i in changes if i.confidence >= sure]
    if changes:
        # The fullest change is the command; every other change must say the same.
        command = max(changes, key=lambda i: (len(i.slots), i.confidence))
        if not all(agrees(i, command) for i in changes):
            return None, "two clauses change knowledge differently"
        surest = max(i.confidence for i in changes if i.name == command.name
                     and i.slots == command.slots)
        return command if surest == command.confidence else with_confidence(
            command, surest), None
    # A command that names something says more than a bare "right" or "no" beside it.
    return max(read, key=lambda i: (bool(i.slots), i.confidence)), None


def with_confidence(intent, confidence: float):
    return type(intent)(intent.name, dict(intent.slots), confidence, intent.text)
