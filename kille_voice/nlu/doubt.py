"""When a free reading that would change knowledge is not taken: the sentence is not a command.

A grammar sentence or an exact line of paraphrases.txt is read as it stands. A sentence the
classifier and the template fit read as learn, relabel, forget, merge or rename changes the
store, and many sentences not meant for the agent share a command's words ("don't forget
your lunch box sweetie", "i said no more cookies before dinner", "I said to my daughter that
I'd ring her on Sunday"). Such a reading is refused (the parser returns None and the
dialogue asks again) when its sentence does not have the shape of the command:

- the command is negated: an auxiliary with "not" ("do not forget", from "don't"), "never",
  "cannot" or "won't", where the template does not negate the same verb ("do not remember
  {object}" is a forget, "do not forget the cup" is not);
- a name slot is not one object noun phrase: before the name stand only determiners,
  possessives ("my", "granddaughter's") and describing words, not a verb ("i said put your
  shoes on"), nor a quantifier that names nothing ("no more cookies"); after the name stand
  only fillers, hedges, politeness words and forms of address ("please", "you know",
  "dear"), a contrast ("i said a shoebox not a shoe"), the thing named again ("cap, you
  know, the hat"), a place ("forget the cup on the table", "near the box"), what is in it
  ("a box of chocolates") or the command's own words ("remove the apple from memory"), not
  a clause or another phrase ("that i'd ring her on sunday", "before dinner"), except in a
  lesson what it is for or has ("the remote for the tv", "a mug with a lid") and a short
  relative clause of the speaker's ("a water bottle that i found"); a
  self-correction ("the sippy cup no wait the lunchbox") starts the phrase anew;
- a one-word name is no noun: spaCy tags it as no noun both in its phrase and where a noun
  must stand ("it is the awesome", "i said maybe", "i said ten"; word lists without spaCy),
  or it is a describing word after a determiner ("the worst", "its fine"); a merge's
  misheard word is exempt ("when i said bare i meant bear");
- "if you would", "if you please" and "if you don't mind" after the name are manners, as
  "please" is (writers H and I);
- an adverb in "-ly" after the name is said of the command, not part of the phrase
  ("Please forget the gnome entirely": writer I; without spaCy ``names.rules_name`` leaves
  it out of the name);
- words the fit skipped right after a slot belong to its phrase ("this is my lunch, hands
  off"); a name ends with no verb's particle ("i said hurry up", "hang on") and starts with
  no -ing word right after "is" ("this is taking ages": the progressive), nor is one -ing
  word there that spaCy tags as a verb ("the baby was crying");
- the sentence judges the thing instead of naming it: "a proper cup of tea", "a right mess"
  (also of a known name); a subject and "be" before the name make a clause about someone
  ("i meant i was a bit sleepy"); "very" or "too" right before a one-word name make it a
  describing word ("this is all very confusing"); a sentence adverb ends no name
  ("retirement apparently"): these three were missed by the word lists without spaCy once
  clauses were read on their own (writers E and H, --nlp rules);
- a lesson's name is a bare noun right after "called" or "named" ("it's called provenance
  research", "it's called sharing"): a thing in view is "called a hairbrush", a bare noun
  names a practice, a subject or a kind (writers G, H and I had three such remarks and no
  such lesson; a bare proper name, "it's called bob", is asked again too, since typed text
  is read in lower case);
- a number before the name, or inside a new one, counts things: "i said 2 units not 4",
  "i said two biscuits", "a nightmare, 3 admissions" (writer J; also of a known name: "i
  said 5 cups not 6" corrects a count, not the last lesson);
- the name is the listener's own thing ("your lunch box", "this is your fault");
- the name is the object of a preposition of its own, inside the slot or just before it
  where the fit skipped the preposition ("i said to my daughter ...", "call the plumber
  about the sink");
- the name is a person or a form of address ("my daughter", "sweetie", "the plumber"), a
  time or an event ("birthday week", "dinner"), a state or a quality ("your fault",
  "happiness"), a place ("kitchen"), a pronoun or a greeting ("yourself", "hello"): not
  something the agent is shown. These are word lists, so they only cover the common cases.
  A name the agent already knows is never refused for its head noun. ("retirement",
  "sharing" and "manners" were added to the unshown nouns from writers G and H.)

Writers K, L and M (tuned on since their third blind score, 58.0% intent+slots with 2
harmful readings acted on unasked):
- chat shorthand for a remark on the sentence ("ngl", "fr", "tbh", "ffs") and spoken tag
  particles ("na") are interjections, chat and dialect forms of address ("m8", "bruv",
  "yaar") vocatives, and emphasis after the name ("only", "itself") a trailing phrase, so
  none is read as (part of) a name: "this is pure boring ngl" had learnt "ngl" at 0.87 (L),
  "this is a pipette na" learnt "pipette na" (K);
- an intensifier ("so", "really", "pure", "totally", "extremely") right before a one-word
  name makes it a describing word as "very" does ("this is pure boring": L);
- ``arguable``: "it is called a X" with a bare "it" names a word as often as the thing in
  view (lessons in G, H, L; remarks in J, M: "it's called a monorepo, look it up", learnt
  at 0.93), and a bare noun after "this one is called" is asked rather than refused (K
  drops articles); the parser lowers such a reading's confidence under the confirm
  threshold (``ParserSettings.arguable_confidence``), which refuses it in a comma part;
  so is a lesson "it is the X" (H's "As I said to the chap at the garage, it's the
  alternator, not the battery." had come within 0.02 of the part floor and crossed it,
  0.82-0.88, when any of several paraphrase lines were tried);
- states and faults of work ("condition", "bug", "issue", "error", ...) are unshown nouns
  ("this is a race condition, not a parser bug", M: learnt at 0.94 when paraphrase lines
  were tried).

Where a reading is doubtful, refusing is better than storing: a refused lesson costs the
tutor one more sentence, a wrong one is kept. The rules were written from the kinds of
sentence in the held-out writers' README (tests/data/nlu_heldout/README.md) and checked on
tests/data/nlu_dev.tsv and writers A-F (so A-F are no longer a clean measure of them; the
clean one is a writer written after). On those, 5 harmful readings became 0 and intent+slots
went from 85.4% to 87.6%, because a wrong name is now refused too ("my frying pan" read as
"pan": a verb where the phrase starts) and names.spacy_name keeps a gerund before the head.

Tried and dropped (each on the dev split and writers A-F):
- "robot" and "kille" among the forms of address that are persons refused the dev lesson
  "this little guy is called a robot": they are only dropped after a name, never refused;
- the command's own words were not allowed inside the slot at first, which refused "remove
  the apple from memory" (dev) and "I would like you to learn that this is a coffee mug" (B);
- any "not" in the template let "don't forget the kettle" through as "do not remember
  {object}": the negated verb itself must be the template's;
- the second-person rule for every intent but learn let "this is your fault" be a lesson;
- the skipped preposition refused for every name refused C's "please forget to the gnome":
  a name the agent knows is exempt;
- the noun check on the word's tag after "it is" (the carrier names.spacy_name uses) read
  "teddy", "whisky", "racecar" as adjectives; after "it is the" they are nouns, and
  "awesome", "maybe", "wow" are not. Alone it refused "the remote for the tv" ("remote" is
  an adjective there too), so the tag in the phrase must say no noun as well; it refused
  D's "when i said bare i meant bear" until a merge's source was exempt;
- refusing every relative clause after the name failed the existing test "this is a plastic
  water bottle that I found" (tests/test_nlu.py): a short one of the speaker's is kept in
  a lesson, not in a forget, relabel, merge or rename.
Tried and dropped on writers I and J (tuned on): for "It's called provenance research, and it
takes years", a comma part followed by a part that starts with "and" as no command of its
own would also refuse a lesson with a remark after it ("This is a kettle, and it's hot"):
the bare noun after "called" is the general shape, and all three such remarks in A-J have it.
The number rule first exempted known names; "i said 5 cups not 6" then read as a relabel
of cup.
Tried and dropped in paraphrases.txt (data, not these rules; on dev and A-J): a 130-line
batch of other registers (label-style lessons, chat-like questions, slang yes/no/bye, work
and family remarks as ood) reached A-J 90.8% and dev 98.5% but read H's "..., it's the
alternator, not the battery." as a lesson at 0.84-0.89 (over the 0.8 floor for a comma
part); a 116-line cut (A-J 91.6%, 0 harmful) changed the refusal reasons the tests here pin
on borderline sentences and the readings of "these are scissors" and "Is this a book?"
(lessons and questions share the classifier's samples per intent). 17 lines (yes, no, bye
and two ood) went in: A-J 89.1 -> 89.9%.
Tried and dropped on writers K-M (tuned on; after the rules above): six paraphrase lines
of M's shell and chat register (a relation with no verb, "rm {object}", "dump memory",
"brb", "nack", "lgtm") reached K-M 79.0% but A-J 89.6% (from 90.3%), as each new line
changes every other line's training sample (the shared random fill and the quota per
intent, model.py); the four slot-free ones alone 76.2% vs 73.4% and A-J 90.1%. Costing a
replaced template word more than a missing one (align.SUBSTITUTE 1.005: "where is my test
tube" read "test", the replaced word being "tube") refused C's "when i have said cop i was
meaning cup" and read two more ood sentences as relations.
WordNet (installed with the README's set-up since the spelling decoder needed it) judges a
new name's head noun where the lists above cannot (``unshown_head``; tuned on writers A-AX
and dev, where it asks about 4 readings that were acted on at >= 0.8 and were wrong, and 2
that were right): a new name whose head WordNet files under no kind of thing a tutor can
show ("this is a vibe ngl", an attribute; "thats a lie tyler", a person) is asked about; so is a
name of several words whose last word WordNet knows as no noun ("here's my controller cara",
"I meant a mousepad né": a form of address or a tag particle after the name). Asked, not
refused: WordNet files "gary" as a person, and a gnome may be called Gary. Also tried: a
one-word new name WordNet does not know at all, asked about, would have caught the typos
"clipbord" and "cuo" of the tuned writers but asked about 30 right names ("scrunchie",
"esky", "molcajete") for 3 wrong ones: not in. ("vibe" is noun.attribute; SHOWN_FILES was
first with noun.Tops, which holds "time" and let "the haddock are ahint the rocks this time o
year" through.) The same test asks about a relation between names of no shown kind
(parse.IntentParser.explain), and the dialogue now asks about a relation read below
confirm_changes_below as it does a lesson (dialogue.confirm CHANGING).

Round ten (2026-12-17; tuned on writers A-AX and dev, with AT-AX opened for the first time;
scored on AY-BC, five new writers): WordNet's test above; a forget or a rename with a clause
about its thing after the name is read and asked about (REASONED); a relation's two-word name
cut to one is put back (parse._compound_in_view); "no lol" is "no"; someone else's "that's
not what I said" reported is asked about (parse._reported). Tuned writers and dev 1,954 ->
1,967 of 2,219; AT-AX 180 -> 182 of 240; readings acted on unasked that change knowledge
wrongly (lessons, changes, relations, "that is not what I said"): writers A-AS and dev
41 -> 27, AT-AX 13 -> 8.
"""

from __future__ import annotations

import functools
from typing import Callable, Sequence

from kille_voice.language import wordnet
from kille_voice.nlu import names
from kille_voice.nlu.align import POLITE, PREPOSITIONS, RELATION_MARK, Fit

# WordNet's files of nouns a tutor can hold up or point at (wordnet.NOUN_FILES): animals,
# artifacts, body parts, communication (a "postcard", a "textbook", a "buoy" are filed there
# only), food, natural objects, plants, possessions ("coin"), shapes and substances. Not the
# Tops (it holds "time" beside "object"), acts, attributes, cognition, events, feelings,
# groups, places, motives, people, phenomena, processes, quantities, relations, states or
# times.
SHOWN_FILES = frozenset({5, 6, 8, 10, 13, 17, 20, 21, 25, 27})
UNSHOWN_KIND = "WordNet files the new name's head under no kind of thing that can be shown"
NO_NOUN_AT_THE_END = "the new name ends in a word WordNet knows as no noun"
# A forget or a rename may give its reason after the name, in a clause about the thing:
# "forget the flange, it is scrap", "forget the stubby holder, its stuffed", "call the bear
# a teddy lol its cuter" (writers A-AX, tuned on: 6 such forgets and renames had been
# refused, and no remark of theirs has this shape). Read, and asked about (``arguable``):
# "forget the quiz, I study mañana" (writer P) starts its clause with someone, not "it".
REASONED = {"forget": "object", "rename": "target"}
BACK_REFERENCES = frozenset("it its it's they theyre they're which".split())
# Auxiliaries a "not" negates as a command ("do not forget" is what "don't forget" becomes).
AUXILIARIES = frozenset(
    "do does did will would should must could can shall may might need".split())
NEGATIONS = frozenset({"never", "cannot", "won't", "wont", "dont", "didnt", "doesnt",
                       "shouldnt", "mustnt", "cant"})
# Quantifiers before a noun that name nothing to be taught: "no more cookies".
# ("a whole" is emphasis, not a name's first word: "this is a whole wahala o", a mess;
# writer AG, tuned on)
NOT_NAMING = frozenset("no none more less fewer enough much whole".split())
# The listener's own thing: not a name the tutor taught.
SECOND_PERSON = frozenset({"your", "yours", "ur", "yer"})
# Forms of address a tutor (or a parent) adds without changing the command.
VOCATIVES = frozenset(
    "dear dearie darling sweetie sweetheart honey love hun buddy mate pal sir madam kiddo "
    "silly dummy "
    # chat and dialect forms of address (writer L: "m8", "bruv"; writer K: "yaar", "ji")
    "m8 bruv fam yaar ji".split())
# Forms of address that are names of things too ("a sugar bowl", "forget the sugar"), so
# no person: dropped only at the end of a sentence, after a name (parse._strip_fillers).
# The US South's "sugar", Spanish "amigo", chat "bro", "dude" and "babe" (writers N-T,
# tuned on: "It's a shoebox sugar", "call the bottle a Coke bottle sugar").
TRAILING_ADDRESS = frozenset("sugar babe bro dude amigo".split())
# Interjections typed after a sentence: "this is a disaster lol". Chat shorthand for a
# remark on the sentence ("ngl", "fr", "tbh", "ffs": writer L) and spoken tag particles
# ("na", writer K: "this is a pipette na") are typed after a name in the same way.
INTERJECTIONS = frozenset(
    "lol haha hahaha duh ugh lmao omg ngl fr tbh ffs smh istg fml jk rofl na "
    # laughter as typed in Spanish and Korean chat, and tag particles after a sentence:
    # Nigerian "sha" and "o", Canadian "eh", "yeah" (writers N-T, tuned on: "this one na
    # cup sha", "this is a molcajete jajaja", "forget the esky mate")
    "jaja jajaja jeje hehe xd lmfao sha o yeah yea "
    # Scots "ken" after a sentence is "you know" (writer L: "i meant shoebox ken")
    "ken "
    # Japanese sentence-final "desu" (the polite copula) and "ne" (a tag, "isn't it"), and
    # French "hein" (writer W, tuned on: "this is hanko stamp desu", "close to the box ne")
    "desu ne hein "
    # gamer chat after a sentence (writer AA, tuned on: "... shoebox mb" is "my bad",
    # "... the controller bruh", "... dw" is "don't worry", "... lmaooo")
    "mb bruh dw".split())
# Words said to the agent or about the sentence itself, after the name: never its name.
ADDRESS = VOCATIVES | INTERJECTIONS | frozenset("robot kille".split())
# Words about the speaker's own sureness or manners, after the name: "... you know",
# "..., i think", "... thanks".
TRAILING_PHRASES = tuple(sorted(
    ("please", "now", "then", "thanks", "thank you", "okay", "ok", "again", "too",
     "i think", "i suppose", "i guess", "i believe", "you know", "you see", "i mean",
     "right", "yes", "yeah", "ok then", "for me", "for now", "sorry", "oops",
     "if you would", "if you please", "if you do not mind",
     # emphasis said after the name (writer K: "conical flask only", "by monday itself")
     "only", "itself",
     # when a new name holds (writer K: "call the cup a beaker from now onwards")
     "from now on", "from now onwards", "onwards", "henceforth",
     # how far, said of the command, without "-ly" (writer Y, tuned on: "forget the gnome
     # altogether", "I meant the quill pen throughout")
     "altogether", "throughout", "forever", "for good", "for ever", "at once",
     "for the present", "for the moment", "for the time being",
     # pointing at the thing again: "is a stapler, this"
     "this", "that", "here", "there", "this one", "that one", "this here", "over here",
     "right here"),
    key=lambda p: -len(p.split())))
# A subject and a form of "be" before a name make a clause about someone ("i meant i was a
# bit sleepy"); "very" or "too" right before one word make it a describing word.
SUBJECTS = frozenset("i we he she they you".split())
DEGREE = frozenset("very too".split())
# Intensifiers that make a one-word name after them a describing word like "very" does
# ("this is pure boring": writer L, Scots "pure"; "this is so boring", writer D). Not
# "pretty" or "quite", which also stand before a noun ("a pretty vase").
DEGREE_BEFORE_ONE_WORD = DEGREE | frozenset("so really pure totally extremely".split())
# Sentence adverbs: a remark about the sentence, never the end of a name (the word lists
# without spaCy kept "retirement apparently").
SENTENCE_ADVERBS = frozenset(
    "apparently honestly actually obviously probably definitely basically seriously frankly "
    "clearly surely".split())
# Judging words after "a": "a proper cup of tea", "a right mess", "a real treat" judge
# the thing rather than name it.
JUDGEMENTS = frozenset("proper right real total complete absolute utter".split())
# Words a name may have before it inside its noun phrase.
INTENSIFIERS = frozenset("very really quite so such pretty little like kind sort of".split())
# Person nouns that also say whom a thing is made for, before its noun: "baby monitor".
FOR_CHILDREN = frozenset("baby kid kids child toddler".split())
PERSON_NOUNS = frozenset(
    "mother mom mum mommy mummy ma dad daddy father pa parent parents son daughter "
    "granddaughter grandson grandchild grandchildren grandma grandmother grandpa "
    "grandfather granny gran nan nana husband wife brother sister sibling aunt auntie uncle "
    "cousin niece nephew friend friends boyfriend girlfriend neighbour neighbor doctor "
    "dentist teacher nurse baby kid kids child children boy girl man woman lady guy "
    "people family mister mr mrs ms miss plumber electrician driver waiter waitress postman "
    "postwoman mailman policeman policewoman officer vet chef builder gardener colleague "
    "manager student pupil headmaster headmistress headteacher coach priest vicar king queen "
    "prince princess mayor bff bestie bf gf bro sis".split()) | VOCATIVES
# A self-correction: what stands before it was taken back ("the sippy cup no wait the
# lunchbox"), so the phrase is judged from after it.
CORRECTIONS = ("no wait", "wait", "no i mean", "i mean", "sorry", "or rather", "rather",
               "no sorry", "oops")
# Times, events, states and evaluations: nothing a tutor puts in front of the camera
# ("my granddaughter's birthday week", "your fault").
UNSHOWN_NOUNS = frozenset(
    "day days week weeks weekend month months year years time times morning afternoon "
    "evening night tonight today tomorrow yesterday birthday anniversary holiday holidays "
    "christmas easter minute minutes hour hours second seconds moment while dinner lunch "
    "breakfast supper tea-time meal party meeting appointment trip visit walk "
    "weather news idea question problem story joke mess warning fun way lot fault surprise "
    "life stop turn chance pleasure shame pity relief disaster nightmare mistake job point "
    "deal end plan dream lesson secret traffic song music noise number emergency past "
    "future ages bedtime playtime teatime retirement sharing manners "
    # states and faults of work (writer M: "this is a race condition, not a parser bug")
    "condition situation issue bug error failure crash outage regression glitch risk "
    "monday tuesday "
    "wednesday thursday friday saturday sunday january february march april may june july "
    "august september october november december".split())
# spaCy's tags of a describing word: "the worst", "its fine" name nothing. A bare word is
# tagged unreliably ("teddy", "whisky" come out as adjectives), so alone only a comparative
# or a superlative counts.
DESCRIBING_TAGS = frozenset({"JJ", "JJR", "JJS", "RB", "RBR", "RBS"})
GRADED_TAGS = frozenset({"JJR", "JJS", "RBR", "RBS"})
INDEFINITE_ARTICLES = frozenset({"a", "an"})
# Tags of a word that can name a thing: nouns, a foreign word, and what spaCy cannot tell.
NOUN_TAGS = ("NN", "FW", "XX", "ADD")
# Endings of nouns for a quality or a state, never a thing on the table: "happiness",
# "electricity", "tourism".
ABSTRACT_ENDINGS = ("ness", "ity", "ism")
# Words that are no thing's name: the listener or the speaker, a greeting.
NOT_THINGS = frozenset(
    "you u ya yourself yourselves me myself us ourselves him himself her herself them "
    "themselves hello hi hey goodbye bye yes no thanks sorry".split())
# One-word replies and evaluations that are no noun: the word-list side of the noun check
# spaCy makes ("i said maybe", "this is awesome").
# Numbers more than one ("one" also stands for the thing: "a red one", "this one").
NUMBER_WORDS = frozenset(
    "two three four five six seven eight nine ten eleven twelve twenty thirty forty fifty "
    "hundred thousand dozen".split())
# Verbs that give a name: "it's called a hairbrush".
NAMING_VERBS = frozenset({"called", "named"})
# The slot of each change that holds a new name the tutor teaches.
NEW_NAME_SLOT = {"learn": "object", "relabel": "object", "merge": "target", "rename": "target"}
NOT_NOUNS = frozenset(
    "maybe perhaps whatever later soon now never always ok okay cool awesome amazing great "
    "brilliant wow ouch yay nope yep yeah nah fine good bad best worst better worse crazy "
    "even".split()) | NUMBER_WORDS | frozenset(
    # chat shorthand for a reply, typed where a name would stand: "i said brb"
    "brb gtg ttyl omw nvm idk imo btw thx ty np gr8 l8r k kk".split())
# A verb's particle, which no name ends with: "hurry up", "hands off".
PARTICLES = frozenset("up down off out away back around on".split())
# Forms of "be": a bare -ing word right after one is the progressive ("this is taking
# ages"), not the first word of a name ("i said rolling pin").
BE = frozenset("is are was were be been am 's".split())
# Prepositions of place: "on the table" says where the thing is; "before dinner" does not.
LOCATIVES = frozenset(
    "on in inside at near behind under beside by next underneath beneath over above below "
    "between against atop".split())
# Before a name, these make it the object of a phrase of its own: "(said) to my daughter",
# "(call the plumber) about the sink".
PHRASE_PREPOSITIONS = PREPOSITIONS | frozenset("about to for from with of without".split())
PLACE_NOUNS = frozenset(
    "kitchen room bedroom bathroom lounge hall hallway house home flat garden yard street "
    "road station office school shop store supermarket park town city village country "
    "world place church hospital".split())


# Two of ``doubt``'s reasons: the name's phrase has more words than the name takes.
NOT_THE_HEAD = "the name is not the head of its phrase"
NOT_THE_WHOLE_PHRASE = "the name does not take the rest of the phrase"


def doubt(intent: str, marked: Sequence[str], template: Sequence[str], fit: Fit,
          slots: dict, objects: Sequence[str], command_words: frozenset[str],
          tags_of: Callable[..., list[tuple[str, str]] | None]) -> str | None:
    """Why the free reading ``intent`` with ``slots`` of the words ``marked`` (fitted to
    ``template`` by ``fit``) should not change knowledge, or None when it may.

    ``command_words``: the fixed words of the intent's templates; inside a slot they are the
    command's own words the fit left there ("remove the apple from memory"), not a clause.
    ``tags_of(span)`` gives spaCy's coarse and fine part of speech of each word of a slot's
    words (("ADJ", "JJS"), ...) or None without a parser; ``tags_of(span, fine_only=True)``
    only the fine one right (the coarse one of a determiner or an auxiliary depends on the
    dependency parse, which the fine tags do without: a third of spaCy's time).
    """
    if _negated(marked, template):
        return "the command is negated"
    for slot in ("object", "source", "target"):
        if slot not in slots or slot not in fit.spans:
            continue
        name = slots[slot]
        start, end = fit.spans[slot]
        if start > 0 and marked[start - 1] in names.DETERMINERS:
            start -= 1
        k = start - 1
        while k >= 0 and k in fit.skipped and marked[k] in POLITE | names.DETERMINERS:
            k -= 1
        if k >= 0 and k in fit.skipped and marked[k] in PHRASE_PREPOSITIONS and \
                name not in objects:
            # "i said to my daughter"; a name the agent knows is the tutor's odd
            # preposition ("please forget to the gnome").
            return "the name belongs to a phrase of its own"
        # Words the fit skipped right after the slot belong to its phrase ("this is my
        # lunch, hands off": "off").
        while end < len(marked) and end in fit.skipped:
            end += 1
        span = list(marked[start:end])
        if start > 0 and marked[start - 1] in DEGREE_BEFORE_ONE_WORD and \
                len(name.split()) == 1 and marked[start] == name and name not in objects:
            # "this is so dull tbh": the fit skipped "so" (a polite word to it), which
            # makes the one word after it a describing word (writer L's kind, --nlp rules)
            return "the name is a describing word"
        if start > 0 and marked[start - 1] in BE and len(name.split()) > 1 \
                and span[0] == name.split()[0] and span[0].endswith("ing") \
                and name not in objects:
            return "the name starts with a verb"
        if start > 0 and marked[start - 1] in BE and span == [name] \
                and name.endswith("ing") and name not in objects \
                and _progressive(name, marked[start - 1], tags_of):
            # "sorry, the baby was crying": one -ing word right after "is", spaCy's VBG.
            return "the name is a verb"
        if start > 1 and marked[start - 1] in BE and start - 2 in fit.skipped \
                and marked[start - 2] in SUBJECTS:
            # "i meant i was a bit sleepy" fitted to "what i meant was {object}": the
            # skipped "i" makes "was" the verb of a clause about someone.
            return "the name is in a clause about someone"
        if intent == "learn" and start > 0 and marked[start - 1] in NAMING_VERBS and \
                marked[start] not in names.DETERMINERS and \
                not marked[start].endswith("'s") and name not in objects and \
                _named_subject(marked, start - 1) == "it":
            # "it's called provenance research", "it's called sharing": a thing shown is
            # "called a hairbrush"; a bare noun after "it is called" names a practice, a
            # subject or a kind, not the thing in view. (After "this one is called" the
            # thing is pointed at, and a writer who drops articles says "this one is called
            # conical flask": ``arguable`` asks about it.)
            return "a bare noun after 'called' names no thing in view"
        if len(span) > 2 and span[0] in ("a", "an") and span[1] in JUDGEMENTS:
            # "this is a proper cup of tea", "that's a right mess": a judgement of it, also
            # of a thing the agent knows.
            return "the sentence judges the thing, it does not name it"
        reason = _not_one_phrase(span, name, objects, command_words, tags_of,
                                 lesson=intent == "learn",
                                 checks_noun=not (intent == "merge" and slot == "source"),
                                 reasoned=intent in REASONED)
        if reason is not None:
            return reason
        if name not in objects and not titled_name(intent, slot, name):
            reason = _not_a_thing(name.split())
            if reason is not None:
                return reason
    return None


def arguable(intent: str, marked: Sequence[str], fit: Fit, slots: dict,
             objects: Sequence[str]) -> str | None:
    """Why a free reading ``doubt`` lets through should still be asked about before it
    changes knowledge (the parser gives it a confidence under the dialogue's
    confirm_changes_below), or None.

    - A lesson "it is called X" (or "named"): a bare "it" points at nothing, and the
      sentence names a word as often as the thing in view. In writers A-M "it's called a
      hairbrush" (G), "a spanner" (H) and "a controller" (L) were lessons, "it's called a
      handover, Kev" (J) and "it's called a monorepo, look it up" (M) remarks about a word.
      A question costs the tutor a yes; a wrong lesson is kept.
    - A lesson "it is the X": see below (writer H).
    - A lesson "this one is called X" with a bare noun X: the thing is pointed at, but a
      bare noun after "called" is mostly a practice or a kind ("it's called sharing": G,
      H, I, J, L); writer K drops articles ("this one is called conical flask only").

    A new name whose first word may describe the thing is asked about as well, wherever in
    the text it was read: ``unsure_new_name``.
    """
    reason = _reason_after(intent, marked, fit, slots)
    if reason is not None:
        return reason
    if intent != "learn" or "object" not in slots or "object" not in fit.spans:
        return None
    start, end = fit.spans["object"]
    after = list(marked[start:end + 2])
    if any(a == "of" and b in ("a", "an") for a, b in zip(after, after[1:])):
        # "a cracker of an arvo", "a nightmare of a week" (writer N, tuned on): "a X of a
        # Y" judges the Y as often as it names an X ("a picture of a cat" does).
        return "'a X of a Y' may judge the Y, not name an X"
    if any(k < start and made_thing(marked[k]) and
           (k == 0 or marked[k - 1] not in POINTING) for k in fit.skipped):
        # "this is called pincushion, the little tomato for the needles" read "tomato"
        # (writer BH, round eleven, tuned on): a thing's noun before the name that the fit
        # left out may be the name itself; not one that points ("Now this yoke here is
        # called a bottle opener": writer BB).
        return LEFT_OUT_NOUN
    if start > 0 and marked[start - 1] in names.DETERMINERS:
        start -= 1
    if start >= 2 and marked[start] == "the" and marked[start - 1] in BE and \
            marked[start - 2] == "it":
        # "..., it's the alternator, not the battery" (writer H): "it is the X" names
        # something already spoken of; no lesson in writers A-M or the dev split has it
        # (they say "it's a shoebox", "this is the remote for the tv").
        return "'it is the X' names something spoken of, not the thing in view"
    if start == 0 or marked[start - 1] not in NAMING_VERBS or slots["object"] in objects:
        return None
    subject = _named_subject(marked, start - 1)
    if subject == "it":
        return "'it is called' names a word as often as the thing in view"
    if marked[start] not in names.DETERMINERS and not marked[start].endswith("'s"):
        return "a bare noun after 'called'"
    return None


LEFT_OUT_NOUN = "a noun the reading left out before the name may be the name"
# WordNet's files of made and growing things (artifact, food, animal, plant): a noun of one
# of them is a thing's name; the other shown kinds hold "okay", "thanks", "call".
MADE_THING_FILES = frozenset({5, 6, 13, 20})
POINTING = frozenset("this that these those the my your our".split())


def made_thing(name: str) -> bool:
    """``name`` (a word, or words joined by spaces) is a noun or a compound WordNet files as
    a made or growing thing ("pincushion", "hard hat", "hot dog"; not "hard cover" nor "hot
    water", which it does not have as one)."""
    # (a single word with other characters is a chat spelling or a number, no noun)
    files = wordnet.files_of(name) if " " in name or name.isalpha() else None
    return files is not None and bool(files & MADE_THING_FILES)


def _reason_after(intent: str, marked: Sequence[str], fit: Fit, slots: dict) -> str | None:
    """Why a forget or a rename with a clause about its thing after the name ("forget the
    heparin vial, its expired") is asked about, or None."""
    slot = REASONED.get(intent)
    if slot is None or slot not in fit.spans or slot not in slots:
        return None
    start, end = fit.spans[slot]
    where = _locate(list(marked[start:end]), slots[slot].split())
    k = start + where[1] if where is not None else end
    while k < len(marked) and (k in fit.skipped or k < end or marked[k] in ADDRESS) and \
            marked[k] not in BACK_REFERENCES:
        k += 1           # ("call the bear a teddy lol its cuter": writer L)
    if k < len(marked) and marked[k] in BACK_REFERENCES:
        return "a clause after the name may be a remark, not the command's reason"
    return None


# Titles that start a thing's proper name: "rename the bear to mr fluffles" (writer R).
TITLES = frozenset("mr mrs ms miss sir dame lady lord dr captain professor king queen prince "
                   "princess".split())


def titled_name(intent: str, slot: str, name: str) -> bool:
    """Whether ``name`` is a title and a name given to a thing by a rename or a merge
    ("sir gnomes-a-lot"): a person's title, but no person ("call the cat a doctor" has no
    name after the title, and stays refused)."""
    words = name.split()
    return intent in ("rename", "merge") and slot == "target" and len(words) > 1 \
        and words[0] in TITLES


def unsure_new_name(intent: str, slots: dict, objects: Sequence[str],
                    tags_of: Callable[..., list[tuple[str, str]] | None]) -> str | None:
    """Why the new name a change teaches (lesson, relabel, merge, rename) should be asked
    about, or None: its first word is one spaCy calls an adjective and the describing
    lists do not know ("capsule bottle", "fancy teapot": ``names.kept_unsure_word``;
    writers N-T, tuned on). Checked on the reading of the whole text, after its clauses and
    comma parts were weighed: checked on a comma part, its lowered confidence refused the
    part ("Sorry dear, this is a magnifying glass." read nothing)."""
    new_slot = NEW_NAME_SLOT.get(intent)
    name = slots.get(new_slot) if new_slot is not None else None
    if name is not None and name not in objects and names.kept_unsure_word(name, tags_of):
        return "the first word of the new name may describe the thing, not name it"
    if name is not None and name not in objects and " " not in name:
        tags = tags_of(["a", name], fine_only=True)
        if tags is not None and _noun_taken_for_adjective(name, tags[1][1], ["a"]):
            return "the new name may be a describing word"
    if name is not None and name not in objects:
        return unshown_head(name)
    return None


def unshown_head(name: str) -> str | None:
    """Why WordNet says the new name ``name`` may name nothing in view, or None (also when
    WordNet is not installed): its head (the whole name when WordNet has it as a compound,
    else its last word) is filed under none of SHOWN_FILES, or a name of several words ends
    in a word WordNet knows as no noun (the module docstring)."""
    if not wordnet.installed():
        return None
    words = name.split()
    files = wordnet.files_of(name) if len(words) > 1 else None
    if files is None:
        files = wordnet.files_of(words[-1])
    if files is None:
        return NO_NOUN_AT_THE_END if len(words) > 1 else None
    if not files & SHOWN_FILES:
        return UNSHOWN_KIND
    return None


def _named_subject(marked: Sequence[str], verb: int) -> str | None:
    """The subject word of the naming verb at ``verb`` ("it" of "it is called"), or None
    where the verb has no "be" and a subject before it."""
    if verb >= 2 and marked[verb - 1] in BE:
        return marked[verb - 2]
    return None


def _progressive(word: str, be: str,
                 tags_of: Callable[..., list[tuple[str, str]] | None]) -> bool:
    """``word`` after the form of "be" ``be`` is the progressive: spaCy's VBG, or without
    spaCy any -ing word after "was" or "were" (no lesson is told in the past) and after
    another form one longer than the nouns "string", "ceiling" and their like."""
    tags = tags_of([word], fine_only=True)
    if tags is None:
        return be in ("was", "were") or len(word) > 7
    return tags[0][1] == "VBG"


def _not_a_thing(words: list[str]) -> str | None:
    """Why a new name is no name of a thing to be shown, or None."""
    # Without spaCy the word lists may keep a whole verb phrase ("wash the cup").
    if any(w in names.DETERMINERS or w in PHRASE_PREPOSITIONS for w in words[1:]) or (
            len(words) > 1 and words[-1] in PARTICLES):
        return "the name is not one phrase"         # "i said hurry up"
    if any(w.isdigit() or w in NUMBER_WORDS for w in words):
        return "a number counts things, it names none"      # "2 units" (word lists)
    if len(words) > 1 and words[0] in DEGREE_BEFORE_ONE_WORD:
        # "pure boring": the word lists keep the intensifier in the name (writer L,
        # --nlp rules); no name of a thing starts with one
        return "the name is a describing word"
    # Any word: "my friend tom" is a person even where the head is a name; but a word for a
    # small child before a thing noun names what the thing is for ("baby monitor", "kids
    # cup": writer X, tuned on).
    if any(w in PERSON_NOUNS and not (k < len(words) - 1 and w in FOR_CHILDREN
                                      and words[-1] not in PERSON_NOUNS)
           for k, w in enumerate(words)):
        return "the name is a person"
    head = words[-1]
    if head in UNSHOWN_NOUNS or head in PLACE_NOUNS or (
            len(head) > 6 and head.endswith(ABSTRACT_ENDINGS)):
        return "the name is not a thing to be shown"
    if any(w in SECOND_PERSON for w in words):
        return "the name is the listener's own"       # "ur password", read as one name
    if any(w in NOT_THINGS for w in words) or (len(words) == 1 and (
            words[0] in NOT_NOUNS or words[0] in INTERJECTIONS)):
        return "the name is no thing's name"
    if len(words) > 1 and words[-1] in SENTENCE_ADVERBS:
        return "the name ends with a remark"          # "retirement, apparently"
    return None


def _negated(words: Sequence[str], template: Sequence[str]) -> bool:
    """Whether ``words`` negate a verb the template does not: "do not forget the cup" is
    not "do not remember {object}" (the template negates "remember", not "forget")."""
    pairs = set(zip(template, template[1:]))
    for i, word in enumerate(words):
        negation = word in NEGATIONS or word.endswith("n't") or (
            word == "not" and i > 0 and words[i - 1] in AUXILIARIES)
        if negation and (word, words[i + 1] if i + 1 < len(words) else "") not in pairs:
            return True
    return False


def _not_one_phrase(span: list[str], name: str, objects: Sequence[str],
                    command_words: frozenset[str],
                    tags_of: Callable[..., list[tuple[str, str]] | None],
                    lesson: bool = False, checks_noun: bool = True,
                    reasoned: bool = False) -> str | None:
    """Why the slot's words ``span`` are not one noun phrase around ``name``, or None.
    ``lesson``: the thing is being shown, so a short relative clause may describe it.
    ``checks_noun``: a one-word name must be a noun. ``reasoned``: a clause about the
    thing named may follow it (REASONED)."""
    name_words = name.split()
    where = _locate(span, name_words)
    if where is None:
        return None              # the name was read from other words (a known name): kept
    first, last = where
    offset = _after_correction(span[:first])
    before, after = span[offset:first], span[last:]
    if before[-2:] == ["pair", "of"] or before[-2:] == ["pairs", "of"]:
        before = before[:-2]     # "a pair of scissors" names the scissors (parse._name)
    if any(w in SECOND_PERSON for w in before):
        return "the name is the listener's own"
    if any(w in NOT_NAMING for w in before):
        return "a quantifier names nothing"
    if any(w in PHRASE_PREPOSITIONS for w in before):
        return "the name belongs to a phrase of its own"
    if any(a in SUBJECTS and b in BE for a, b in zip(before, before[1:])):
        return "the name is in a clause about someone"    # "i meant i was a bit sleepy"
    if any(w.isdigit() or w in NUMBER_WORDS for w in before):
        # "i said 2 units not 4", "i said two biscuits": how many, not what (of a known
        # name too: "i said 5 cups not 6" corrects a count, not the last lesson).
        return "a number counts things, it names none"
    if len(name_words) == 1 and name not in objects and before and \
            before[-1] in DEGREE_BEFORE_ONE_WORD:
        return "the name is a describing word"            # "this is all very confusing"
    tags = None
    hedged = _in_phrases(before, TRAILING_PHRASES)
    for k, word in enumerate(before):
        if (k in hedged or word in names.DETERMINERS or word in INTENSIFIERS
                or word in names.ADJECTIVES or word in POLITE or word.endswith("'s")
                or word.isdigit() or word in name_words or word in command_words):
            continue             # "radio, a radio": the name said twice
        if tags is None:
            tags = tags_of(span) or [("", "")] * len(span)
        tag = tags[offset + k][0]
        if tag in ("ADJ", "NUM", "DET") or (not tag and names.describes(word)):
            continue
        return NOT_THE_HEAD
    if len(name_words) == 1 and name not in objects:
        if tags is None:
            tags = tags_of(span, fine_only=True) or [("", "")] * len(span)
        fine = tags[first][1]
        if fine in GRADED_TAGS and not (before and before[-1] in names.DETERMINERS):
            # A bare noun in "-ier" or "-er" reads as a comparative after "said" ("no i
            # said pacifier": writer X, tuned on); after "the" the tagger tells the noun
            # ("the pacifier", "the carrier") from the comparative ("the happier").
            as_noun = tags_of(["the", name_words[0]], fine_only=True)
            if as_noun is not None and as_noun[1][1].startswith(NOUN_TAGS):
                fine = as_noun[1][1]
        if fine in GRADED_TAGS and not graded_form_of_a_word(name):
            fine = "NN"          # "a caliper", "no i said caliper": no "calip" to grade
        if fine in GRADED_TAGS or (fine in DESCRIBING_TAGS and before
                                   and before[-1] in names.DETERMINERS
                                   and not _noun_taken_for_adjective(name, fine, before)):
            return "the name is a describing word"
        # Where a noun must stand ("it is the ..."), spaCy still reads it as no noun:
        # "awesome", "maybe", "wow", "ten", "later" (a bare word after "it is" is read as
        # a predicate, so "teddy" and "whisky" would be adjectives there).
        # Neither is a misheard word a merge starts from ("when i said bare i meant bear"),
        # nor a word the phrase around it shows to be a noun ("the remote for the tv").
        # (Asked only where the phrase does not show it to be one: a parse saved.)
        as_noun = tags_of(["the", name_words[0]], fine_only=True) if checks_noun and \
            not fine.startswith(NOUN_TAGS) and not _noun_taken_for_adjective(
                name, fine, before) else None
        if as_noun is not None and not as_noun[1][1].startswith(NOUN_TAGS):
            return "the name is not a noun"
    rest = _without_trailing(after)
    if len(rest) == 1 and _manner_adverb(rest[0], span, tags_of):
        return None              # "forget the gnome entirely": said of the command
    if not rest or all(w in command_words for w in rest):
        return None              # "remove the apple from memory": the command's own words
    if rest[0] == "not":
        rest = rest[1:]          # "i said a shoebox not a shoe"
    if rest and rest[0] in ("a", "an", "the") and len(rest) <= 4 and not any(
            w in names.PHRASE_ENDS or (w in names.PRONOUNS and (w, k) != ("one", len(rest) - 1))
            for k, w in enumerate(rest[1:], start=1)):
        return None              # the thing named again: "cap, you know, the hat", "a red one"
    if rest and (rest[0] in PREPOSITIONS or rest[0].startswith(RELATION_MARK)) and \
            names.known_suffix([w for w in rest[1:] if w not in names.DETERMINERS],
                               objects) is not None:
        return None              # "forget the cup near the box"
    if rest and _is_place(rest):
        return None              # "forget the cup on the table"
    if len(rest) in (2, 3, 4) and (rest[0] == "of" or (lesson and rest[0] in ("for", "with"))) \
            and not any(w in names.PHRASE_ENDS or w in names.PRONOUNS or w in UNSHOWN_NOUNS
                        or w in SECOND_PERSON for w in rest[1:]):
        # What is in it ("a box of chocolates"), and in a lesson what it is for or has
        # ("the remote for the tv", "a mug with a lid").
        return None
    if lesson and _short_relative_clause(rest):
        return None              # "this is a water bottle that i found"
    if reasoned and rest[0] in BACK_REFERENCES:
        return None              # "forget the flange, it is scrap": asked (``arguable``)
    return NOT_THE_WHOLE_PHRASE


def _noun_taken_for_adjective(word: str, fine: str, before: Sequence[str]) -> bool:
    """A lone new name after "a" that the small model tags as an adjective though nothing
    in its shape describes: "a thimble" is JJ, like "humble" (writer AI, tuned on). No
    adjective stands alone after "a", so it is read as the noun, and asked about
    (``unsure_new_name``); "a stapled", "a lovely" keep their refusal."""
    if fine in GRADED_TAGS and not graded_form_of_a_word(word):
        return True              # "a caliper" is JJR, but there is no "calip" to grade
    return (fine == "JJ" and bool(before) and before[-1] in INDEFINITE_ARTICLES
            and not names.describes(word) and not word.endswith(("ed", "ing", "est")))


def graded_form_of_a_word(word: str) -> bool:
    """Whether ``word``, which spaCy's small model tags as a comparative or superlative
    (JJR, JJS, RBR, RBS), is one of a word: its stem less "-er" or "-est" (also with a
    doubled consonant undone, "-i" as "-y" and a silent "e" kept: "bigger", "happier",
    "nicer") is a word of the pronunciation dictionary. The tagger grades nouns by their
    ending ("caliper" JJR, lemma "calip"; writer AQ, tuned on): a noun with no stem to grade
    is a noun. Irregular forms ("better", "worst") are words of the describing lists. True
    where there is no dictionary, so that the tag decides as before."""
    dictionary = _dictionary_words()
    if not dictionary or word in names.ADJECTIVES or word in NOT_NOUNS:
        return True
    for ending in ("est", "er"):
        if word.endswith(ending) and len(word) > len(ending) + 1:
            stem = word[:-len(ending)]
            stems = {stem, stem + "e"}
            if len(stem) > 2 and stem[-1] == stem[-2]:
                stems.add(stem[:-1])
            if stem.endswith("i"):
                stems.add(stem[:-1] + "y")
            return any(s in dictionary for s in stems)
    return True                  # not a regular graded form: the tag decides


@functools.lru_cache(maxsize=1)
def _dictionary_words() -> frozenset[str]:
    from kille_voice.language.spelled_names import dictionary_words   # lazy: 0.2 s once
    return frozenset(dictionary_words())


def _manner_adverb(word: str, span: list[str],
                   tags_of: Callable[..., list[tuple[str, str]] | None]) -> bool:
    """``word``, after the name among the slot's words ``span``, is an adverb in "-ly"
    ("entirely", "completely"): spaCy's RB there, or without spaCy any such word of more
    than four letters (it stands after the name, so "jelly" or "family" would be in it)."""
    if not (word.endswith("ly") and len(word) > 4) or word not in span:
        return False
    tags = tags_of(span, fine_only=True)
    return tags is None or tags[len(span) - 1 - span[::-1].index(word)][1] == "RB"


def _short_relative_clause(words: list[str]) -> bool:
    """"that i found", "which we bought": a relative pronoun, the speaker as its subject and
    at most three more words, none of them the listener or a pointer."""
    return (2 <= len(words) <= 5 and words[0] in ("that", "which")
            and words[1] in ("i", "we", "i've", "we've", "i'd", "my", "our")
            and not any(w in SECOND_PERSON or w in names.PRONOUNS or w in NOT_THINGS
                        for w in words[2:]))


def _is_place(words: list[str]) -> bool:
    """A prepositional phrase of place: a locative (or a known relation), an article, and a
    short noun phrase with no clause in it ("on the table", "in front of the sink")."""
    k = 0
    if words[0].startswith(RELATION_MARK):
        k = 1
    elif words[0] in LOCATIVES:
        k = 1
        for joint in (("front", "of"), ("top", "of"), ("to",), ("of",)):
            if tuple(words[k:k + len(joint)]) == joint:
                k += len(joint)
                break
    else:
        return False
    rest = words[k:]
    return (1 < len(rest) <= 4 and rest[0] in names.DETERMINERS and rest[0] not in NOT_NAMING
            and not any(w in names.PHRASE_ENDS or w in names.PRONOUNS for w in rest[1:]))


def _after_correction(words: list[str]) -> int:
    """The index just past the last self-correction in ``words`` (0 when there is none)."""
    for i in range(len(words) - 1, -1, -1):
        for marker in CORRECTIONS:
            parts = marker.split()
            if words[i:i + len(parts)] == parts:
                return i + len(parts)
    return 0


def _in_phrases(words: list[str], phrases: Sequence[str]) -> set[int]:
    """The indices of ``words`` that belong to one of ``phrases`` ("you know")."""
    covered: set[int] = set()
    for phrase in phrases:
        parts = phrase.split()
        if len(parts) < 2:
            continue             # single words ("right", "this") are judged as words
        for i in range(len(words) - len(parts) + 1):
            if words[i:i + len(parts)] == parts:
                covered.update(range(i, i + len(parts)))
    return covered


def _locate(span: list[str], name_words: list[str]) -> tuple[int, int] | None:
    """Where the name's words stand in the slot's words (the last place), allowing a plural
    or a possessive ending on the last word, or None."""
    n = len(name_words)
    for first in range(len(span) - n, -1, -1):
        words = span[first:first + n]
        if words[:-1] == name_words[:-1] and _same_word(words[-1], name_words[-1]):
            return first, first + n
    return None


def _same_word(said: str, name: str) -> bool:
    return said == name or said in (name + "s", name + "es", name + "'s") or (
        name.endswith("y") and said == name[:-1] + "ies")


def _without_trailing(words: list[str]) -> list[str]:
    """``words`` without politeness words, forms of address and hedges, and without the
    pointers at their end."""
    hedged = _in_phrases(words, TRAILING_PHRASES)      # "cap, you know, the hat"
    words = [w for k, w in enumerate(words)
             if k not in hedged and w not in POLITE and w not in ADDRESS]
    changed = True
    while changed and words:
        changed = False
        for phrase in TRAILING_PHRASES:
            parts = phrase.split()
            if words[-len(parts):] == parts:
                words = words[:-len(parts)]
                changed = True
                break
    return words
