"""Object names out of noun phrases: "a red coffee mug" -> coffee mug.

The thesis took the noun phrase of the tutor's sentence as the object name and dropped
adjectives and subordinate clauses (MaltParser). Here spaCy's parse does that: the head
noun plus its compounds, without determiners, adjectives, prepositional phrases and
relative clauses. Without spaCy, word lists do a rougher job of the same.

A name the agent already knows wins when the phrase ends with it, because the small spaCy
model misreads some names ("paint can": "can" becomes a modal verb). A gerund right before
the head is part of the name ("frying pan", "walking stick", "rolling pin"): the small model
tags it as a verb, which left "pan", "stick" and "pin" (dev split, writers E and F).
"""

from __future__ import annotations

from typing import Any, Sequence

from kille_voice.language.names import grammar_name

DETERMINERS = frozenset(
    "a an the this that these those my your our his her their its some any all every each "
    "another one two three several many few no".split())
# Words that point at the object instead of naming it: "this is it", "forget that".
PRONOUNS = frozenset(
    "it this that these those they them one thing things object objects something "
    "anything everything what which here there other another "
    # names no thing: "I said nothing of the kind" (writer Y) is no relabel to "nothing"
    "nothing".split())
# Where a noun phrase stops: a relative clause, a prepositional phrase, a comparison.
PHRASE_ENDS = frozenset(
    "that which who whom whose where when i you we he she they with without from of on in at "
    "for by near behind under over above below beside next like than to and or but not "
    "please now again too here there "
    # place adverbs end a phrase as "here" does ("this is a disaster cheerios everywhere":
    # writer X, tuned on, read by the word lists as one name)
    "everywhere anywhere somewhere nowhere".split())
ADJECTIVES = frozenset(
    "red green blue yellow black white orange purple pink brown grey gray golden silver "
    "dark light bright big small little large tiny huge giant old new young nice pretty "
    "favourite favorite lovely beautiful ugly dirty clean empty full tall short long round "
    "square soft hard heavy shiny cute funny strange weird".split())


def known_suffix(words: Sequence[str], known: Sequence[str]) -> str | None:
    """The longest known name the word sequence ends with."""
    best = None
    text = " ".join(words)
    for name in known:
        if (text == name or text.endswith(" " + name)) and (best is None or len(name) > len(best)):
            best = name
    return best


def rules_name(words: Sequence[str], known: Sequence[str] = ()) -> str | None:
    """Object name from a phrase by word lists alone."""
    kept: list[str] = []
    for i, word in enumerate(words):
        if word in PHRASE_ENDS and i > 0 and kept:
            break
        kept.append(word)
    had_determiner = bool(kept) and kept[0] in DETERMINERS
    while kept and kept[0] in DETERMINERS:
        kept.pop(0)
    # Describing words go; a last word after "a"/"the" is the noun even if it could be an
    # adjective ("an orange"), but "this is red" names nothing.
    while kept and len(kept) > 1 and describes(kept[0]):
        kept.pop(0)
    # An adverb after the noun is said of the command ("forget the bear entirely"); a noun
    # in "-ly" ends in "fly", "ply" or is short ("jelly", "lily", "butterfly").
    while len(kept) > 1 and _adverb_after(kept[-1]):
        kept.pop()
    if not kept or (not had_determiner and len(kept) == 1 and describes(kept[0])):
        return None
    if len(kept) > 3 or kept[-1] in PRONOUNS or any(w in PHRASE_ENDS for w in kept):
        return known_suffix(kept, known)
    singular = _singular(kept, known)
    return grammar_name(" ".join(singular if singular is not None else kept))


# Adjectives of what a thing is made of: they describe it ("a plastic water bottle").
MATERIALS = frozenset(
    "plastic wooden metal metallic glass paper cardboard ceramic leather rubber steel iron "
    "silver gold golden cotton woollen wool china stone".split())
# Adjectives that pick out or grade the thing, never a kind of it: "your other sock", "pure
# boring" (Scots "pure" is "very": writer L).
NOT_KINDS = frozenset(
    "other same whole entire only main own usual pure real proper total complete absolute "
    "utter right wrong true actual certain particular good bad great special normal "
    "typical original general final classic basic similar regular popular personal local "
    "ideal natural essential critical fantastic magic".split())
# Endings of classifying adjectives, which say what kind of thing it is and are no more or
# less so ("conical flask", "mechanical keyboard", "electric kettle"); an evaluating one
# ("fancy teapot") describes the thing and is dropped.
KIND_ENDINGS = ("al", "ic", "ar", "ary")


def _names_a_kind(token: Any, head: str, known: Sequence[str]) -> bool:
    """Whether an adjective right before the head noun is part of the name, a kind of the
    thing ("conical flask", "mechanical keyboard": writers K and M, tuned on), not a word
    describing it: a classifying ending (``KIND_ENDINGS``), no colour, size or other word
    of ADJECTIVES, no material, nothing ``describes`` reads as describing ("-ful", "-ous",
    ...), and not before a name the agent knows ("a plastic bottle" is the bottle)."""
    word = token.lower_
    return (token.tag_ == "JJ" and token.dep_ == "amod" and word.isalpha()
            and len(word) > 4 and word.endswith(KIND_ENDINGS)
            and word not in ADJECTIVES and word not in MATERIALS and word not in NOT_KINDS
            and not describes(word)
            and head.lower() not in known)


# Adjectives in "-ing" that judge the thing ("an amazing cup"), unlike the gerunds that
# name a kind of it ("a magnifying glass", which the small model also tags JJ).
JUDGING_ING = frozenset(
    "amazing interesting boring charming stunning annoying exciting surprising disgusting "
    "shocking frightening relaxing inspiring loving caring matching missing working amusing "
    "confusing terrifying fascinating pleasing promising refreshing striking tempting "
    "thrilling appealing depressing embarrassing entertaining smashing cracking ripping "
    "freezing boiling".split())


def may_name_a_kind(word: str) -> bool:
    """Whether an adjective before the head noun, as spaCy's small model tags it, may be
    part of the thing's name rather than a word describing it: no word of the closed
    describing lists (colour, size, age, judgement, material, ``NOT_KINDS``, ``JUDGING_ING``),
    no describing ending (``describes``).

    The small model tags a modifier it does not know as an adjective: "a magnifying glass",
    "a capsule bottle", "a vegemite jar", "a stubby holder" lost their first word, and the
    lesson was stored under "glass", "bottle", "jar" and "holder" without a question
    (writers N, R, S and T: 8 of the 17 changes they did not mean that the dialogue would
    have made unasked). Such a word is as often a judgement the lists lack ("a fancy
    teapot", writer K), so a name that keeps it is asked about (``kept_unsure_word``).
    """
    return (len(word) > 2 and all(part.isalpha() for part in word.split("-"))
            and word not in ADJECTIVES and word not in MATERIALS and word not in NOT_KINDS
            and word not in JUDGING_ING and word not in DETERMINERS and not describes(word))


def kept_unsure_word(name: str, tags_of: Any) -> bool:
    """Whether the first word of a new ``name`` of several words is one that may describe
    the thing instead of naming it: an adjective to spaCy (after "it is a") that
    ``may_name_a_kind`` kept, other than a classifying one ("conical flask": certain
    enough, writers K and M). ``tags_of(words, fine_only=True)``: the parser's tagger, None
    without spaCy (the word lists cannot tell, and keep the word)."""
    words = name.split()
    if len(words) < 2 or words[0].endswith(KIND_ENDINGS):
        return False
    tags = tags_of(["a"] + words, fine_only=True)
    return tags is not None and tags[1][1] == "JJ" and may_name_a_kind(words[0])


def _adverb_after(word: str) -> bool:
    return len(word) > 6 and word.endswith("ly") and not word.endswith(("fly", "ply"))


def describes(word: str) -> bool:
    return word in ADJECTIVES or word in ("very", "really", "quite") or word.endswith(
        ("ful", "ous", "ive", "ish", "less", "able", "ible", "ly"))


def _singular(words: Sequence[str], known: Sequence[str]) -> list[str] | None:
    """"gnomes" -> gnome, "boxes" -> box, when the singular is a known name."""
    last = words[-1]
    for cut in ("es", "s"):
        if last.endswith(cut) and len(last) > len(cut) + 1:
            candidate = list(words[:-1]) + [last[:-len(cut)]]
            if " ".join(candidate) in known:
                return candidate
    return None


def spacy_name(doc: Any, start_char: int, end_char: int,
               known: Sequence[str] = (), lemmatized: Any = None) -> str | None:
    """Object name from the characters [start_char, end_char) of a parsed spaCy Doc.
    ``lemmatized(doc)``: the doc with its lemmas, where they were left out of the parse
    (they are read only for a plural head)."""
    span = doc.char_span(start_char, end_char, alignment_mode="expand")
    if span is None or len(span) == 0:
        return None
    tokens = list(span)
    cut = len(tokens)
    for i, tok in enumerate(tokens):
        # A relative clause or prepositional phrase ends the name: "the cup that I bought".
        if tok.dep_ in ("relcl", "acl") or tok.tag_ in ("WDT", "WP", "WP$"):
            cut = min(cut, max(0, tok.left_edge.i - span.start))
        if tok.dep_ == "prep" and i > 0:
            cut = min(cut, i)
        if tok.lower_ in PHRASE_ENDS and i > 0 and tok.pos_ in ("ADP", "SCONJ", "PRON", "CCONJ",
                                                               "PART", "ADV"):
            cut = min(cut, i)
    tokens = [t for t in tokens[:cut] if not t.is_punct]
    words = [t.lower_ for t in tokens]
    had_determiner = bool(words) and words[0] in DETERMINERS
    while words and words[0] in DETERMINERS:
        words.pop(0)
        tokens.pop(0)
    if not tokens:
        return None
    nouns = [t for t in tokens if t.pos_ in ("NOUN", "PROPN")]
    name = None
    if nouns:
        head = nouns[-1]
        first = head.i
        # The head's compounds ("coffee" in "coffee mug", "t-" in "t-shirt"), not its
        # adjectives; the name is read from the text so hyphens and "'s" stay as typed.
        while first - 1 >= tokens[0].i:
            tok = doc[first - 1]
            hyphen = (tok.text == "-" and not tok.whitespace_ and first - 2 >= 0
                      and not doc[first - 2].whitespace_)
            # A gerund right before the head is part of an object's name ("frying pan",
            # "walking stick", "rolling pin"), which the small model tags as a verb.
            gerund = tok.tag_ == "VBG" and first == head.i
            if (tok.dep_ in ("compound", "nmod") or tok.pos_ in ("NOUN", "PROPN") or hyphen
                    or gerund or (doc[first].text == "-" and not tok.whitespace_)):
                first -= 1
            else:
                break
        if first == head.i and first - 1 >= tokens[0].i and \
                _names_a_kind(doc[first - 1], doc.text[doc[first].idx:head.idx + len(head.text)],
                              known):
            first -= 1           # "conical flask", "petri dish" (writer K)
        elif first - 1 >= tokens[0].i and doc[first - 1].tag_ == "JJ" and \
                doc[first - 1].dep_ == "amod" and may_name_a_kind(doc[first - 1].lower_):
            first -= 1           # "magnifying glass", "hot water bottle": asked about
        name = doc.text[doc[first].idx:head.idx + len(head.text)]
        parts = name.split()
        if head.tag_ in ("NNS", "NNPS"):
            if lemmatized is not None:
                head = lemmatized(doc)[head.i]
            singular = " ".join(parts[:-1] + [head.lemma_.lower()])
            if singular in known:
                name = singular
    known_name = known_suffix(words, known)
    if name is None and known_name is None and not had_determiner and all(
            t.pos_ in ("ADJ", "ADV", "VERB", "AUX") for t in tokens):
        return None
    if known_name is not None and (name is None or len(known_name.split()) >= len(name.split())):
        name = known_name
    if name is None:
        return rules_name(words, known)
    if name.split()[-1] in PRONOUNS:
        return None
    return grammar_name(name)
