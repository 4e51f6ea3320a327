"""What the agent says, as data: one template per situation.

The policy decides *what* happens and picks a key; the wording lives here so it can be
changed (or translated) without touching the logic. Templates use ``str.format`` fields;
``phrase(key, **fields)`` fills them in. The thesis's own wording is kept where it had one
(sections 3.3 and Appendix A).
"""

from __future__ import annotations

from typing import Iterable

from kille_voice.errors import ErrorCode, KilleError

REPLIES: dict[str, str] = {
    # session
    "greet": "Hello, I want to learn some objects!",
    "bye": "Goodbye! I will remember what you taught me.",
    # objects
    "learned": "Ok, I learned {name}.",
    "recognized": "The object is thought to be {a_name}.",
    "unknown": "I don't know what this is.",
    "unknown_looks_like": "I don't know this one; it looks like {a_kind}.",
    "unknown_described": "I don't know this one; it is {a_thing}.",
    "unknown_coloured_looks_like": "I don't know this one; it is {colour} and looks like "
                                   "{a_kind}.",
    # no instance matched, but one taught object's stored view has this view's size, shape
    # and colours: a guess that it is that object turned (issue 14.1, the backs)
    "back_guess": "I'm not sure; perhaps it is the {name}, from a side I haven't seen.",
    "unlearned": "Ok, sorry. I forgot about it.",
    "unlearned_ask": "Ok, sorry. I forgot about it. What is it called?",
    "forgot": "Ok, I forgot all {names}.",
    "renamed": "Ok, from now on I call the {old} {a_name}.",
    "merged": "Ok, everything I knew as {source} is now {target}.",
    "ask_more": "Could you show me more of {name}?",
    "ask_turn": "Could you turn the {name} a bit to the {direction}?",
    "ask_other_side": "Could you show me the back of the {name} too?",
    # a name is asked for again: it may be said, typed or spelled (issue 12 A)
    "ask_name_after_no": "Sorry. What is it then? You can also type or spell it.",
    "ask_name_again": "Sorry. What is it called? You can also type or spell it.",
    # confirmation before storing
    "confirm_heard": "Did you say {name}?",
    "confirm_similar": "Did you mean {known}?",
    "kept_new_name": "Ok, I learned {name}, and I will keep it apart from {known}.",
    # a name the speech grammar does not hold yet (issue 12 A)
    "confirm_new_name": "Is it called {a_name}?",
    "type_name": "Please type the name, or spell it.",
    # a spelled name was denied: once more, then only typing (a third try would only
    # try the tutor)
    "spell_again": "Sorry. Could you spell it again, or type it?",
    "type_name_only": "Sorry. Please type the name.",
    # two spoken turns in a row refused: perhaps a name the grammar cannot hold (said once)
    "offer_spelling": "Sorry, I didn't catch that. If it is a new name, you can type it "
                      "or spell it.",
    # a reading that would change what I know, or a typo: "Did you mean '...'?" is
    # confirm_similar with the sentence in quotes; these are the sentences it quotes
    "reading_learn": "this is {a_object}",
    "reading_relabel": "I said {a_object}",
    "reading_forget": "forget the {object}",
    "reading_merge": "when I said {source} I meant {target}",
    "reading_rename": "call the {source} {a_target}",
    "reading_relation": "the {target} is {relation} the {landmark}",
    "reading_correct": "yes",
    "reading_deny": "no",
    "reading_wrong": "that is not what I said",
    # a "yes" read loosely from free text while a question is open: the question stays open
    "yes_or_no": "Sorry, is that a yes or a no?",
    "change_declined": "Ok, I leave everything as it was.",
    # which object is meant, with several in view (issue 12 B)
    "which_one": "Which one do you mean \u2014 {options}?",
    "cannot_choose": "Sorry, I can't tell which one you mean.",
    "nothing_to_choose": "I wasn't asking which object you mean. You can say for example "
                         "'the left one is a cup'.",
    "region_named_other": "I just learned {side} as {a_old}. Is it really {a_name}?",
    "recognised_other": "I know this as the {old}. Is it really {a_name}?",
    "position_left": "the left one",
    "position_right": "the right one",
    "position_middle": "the middle one",
    "position_nth": "the {nth} one from the left",
    "position_only": "this one",
    "position_others": "one of the others",
    "scene_known": "{side} is {a_name}",
    "scene_unknown": "I don't know {side}",
    "scene_back_guess": "{side} may be the {name}, from a side I haven't seen",
    "scene_looks_like": "{side} is new to me but looks like {a_kind}",
    # help (issue 15)
    "help_examples": "You can say for example {examples}.",
    "help_empty": "Show me an object and say for example 'this is a book'. "
                  "You can also ask 'what do you know'.",
    # yes/no questions about relations (issue 15)
    "relation_yes": "Yes, the {target} is {relation} the {landmark} ({percent}% likely).",
    "relation_no": "No, I don't think the {target} is {relation} the {landmark} "
                   "({percent}% likely).",
    "relation_unsure": "I'm not sure whether the {target} is {relation} the {landmark} "
                       "({percent}% likely).",
    "unknown_relation": "I don't know the relation '{relation}' yet.",
    # relations
    "seen_two": "One of the objects is {first}, the other is {second}. "
                "Please tell me where these things are.",
    "seen_many": "I see {names}. Please tell me where these things are.",
    "relation_learned": "Okay, this relation is called '{relation}'.",
    "relation_contradicted": "To me the {target} looks {opposite} the {landmark}. Is it "
                             "really {relation} it?",
    "relation_described": "The {target} is {relation} the {landmark}.",
    "relation_reinforced": "Ok, I learned that the {target} is {relation} the {landmark}.",
    "ask_where": "Sorry. Please tell me where these things are.",
    "no_relations_yet": "I don't know any relations yet. Please tell me where these things are.",
    # what do you know
    "knowledge": "I know {objects}.",
    "knowledge_relations": "I know {objects}, and the relations {relations}.",
    "knowledge_empty": "I don't know anything yet. Show me an object and tell me what it is.",
    # honest answers to input that cannot be acted on (nothing is stored)
    "not_understood": "Sorry, I didn't understand that. You can say for example "
                      "'this is a book' or 'what is this'.",
    "not_heard": "I didn't hear anything.",
    "not_caught": "Sorry, I didn't catch that. Could you say it again?",
    "nothing_in_view": "I don't see anything. Please hold the object in front of me, "
                       "between 70 and 100 cm away.",
    "too_little_detail": "I can't see enough detail on it. Please hold it closer or turn it "
                         "towards me.",
    "only_one_object": "I only see one object. Please show me two.",
    "unknown_in_pair": "One of the objects is {known}, but I don't know the other one. "
                       "Please tell me what it is.",
    "all_unknown_pair": "I don't know these objects yet. Please tell me what they are, for "
                        "example 'the left one is a cup'.",
    "not_in_view": "I don't see {a_name} here. I see {names}.",
    "ambiguous_pair": "I see two things I think are {name}, so I can't tell them apart.",
    "nothing_to_confirm": "I haven't recognised anything yet, so there is nothing to confirm.",
    "nothing_to_deny": "There is nothing to say no to. What would you like to show me?",
    "nothing_to_unlearn": "I haven't learned anything yet, so there is nothing to forget.",
    "nothing_to_relabel": "I haven't learned anything yet. Show me an object and tell me "
                          "what it is.",
    "unknown_name": "I don't know anything called {name}.",
    "same_name": "{name} and {name} are the same name, so there is nothing to merge.",
    # a stage below the dialogue refused (its ErrorCode is mapped in ERROR_REPLIES)
    "relations_none_known": "I don't know any spatial relations yet.",
    "no_depth": "I can't tell how far away that object is.",
    "no_centre": "I can't see enough detail to find that object's centre.",
    "one_object_no_relation": "I only see one object, so I can't say where it is relative "
                              "to another.",
    "same_name_in_view": "I see two objects with the same name, so I can't tell which is "
                         "which.",
    "target_not_in_view": "I don't see the {name}.",
    "name_taken": "I already know something called {new!r}; merge {old!r} into it instead.",
    # Said once a session, after the lesson that first pushes a name out of the speech
    # recogniser's grammar (it holds only the most recently taught names; see
    # language/grammar.py MAX_TAUGHT_NAMES); the name is still known by sight and typed.
    "names_left_out": "I know more names than I can listen for now; the ones I haven't been "
                      "taught for longest I'll understand only when typed.",
}

# What the dialogue says when a stage raises a KilleError with one of these codes; the
# error's ``fields`` fill the template. A code missing here (or an error without a code)
# is answered with the error's own sentence, as before codes existed.
ERROR_REPLIES: dict[ErrorCode, str] = {
    ErrorCode.RELATIONS_NONE_KNOWN: "relations_none_known",
    ErrorCode.PERCEPTION_NO_DEPTH: "no_depth",
    ErrorCode.PERCEPTION_NO_CENTRE: "no_centre",
    ErrorCode.PERCEPTION_ONE_OBJECT: "one_object_no_relation",
    ErrorCode.PERCEPTION_SAME_NAME: "same_name_in_view",
    ErrorCode.PERCEPTION_NOT_IN_VIEW: "target_not_in_view",
    # In a conversation the depth band and the keypoint count mean nothing to the tutor:
    # what to do about it does.
    ErrorCode.PERCEPTION_NOTHING_IN_FRONT: "nothing_in_view",
    ErrorCode.PERCEPTION_NOTHING_IN_BAND: "nothing_in_view",
    ErrorCode.PERCEPTION_TOO_LITTLE_DETAIL: "too_little_detail",
    # The store's sentence quoted the name ('box'); the dialogue's own check says it
    # without quotes, and one sentence is kept for both.
    ErrorCode.KNOWLEDGE_UNKNOWN_NAME: "unknown_name",
    ErrorCode.KNOWLEDGE_NAME_TAKEN: "name_taken",
}


class Phrase(str):
    """A filled-in template that remembers its key, so a ``SystemTurn`` built from it can
    carry the key (``SystemTurn.reply``) without every call site naming it twice.

    Tried and dropped: a ``say(act, key, **fields)`` helper. Template fields such as
    ``relation`` and ``objects`` collide with SystemTurn's own arguments, and the
    questions in dialogue.confirm pass a finished sentence along before a turn is built.
    Joining phrases (f-strings, ``listing``) gives a plain str: such a turn names its
    key explicitly, or carries none.
    """

    key: str

    def __new__(cls, text: str, key: str) -> "Phrase":
        self = super().__new__(cls, text)
        self.key = key
        return self


def phrase(key: str, **fields: object) -> Phrase:
    """The sentence for ``key`` with its fields filled in."""
    return Phrase(REPLIES[key].format(**fields), key)


def error_reply(error: KilleError) -> Phrase | None:
    """The dialogue's sentence for a stage's coded error, or None when it has none."""
    key = ERROR_REPLIES.get(error.code)
    return None if key is None else phrase(key, **error.fields)


# An unknown object by the shape perception.describe gives it ("a red box-like thing").
SHAPE_THINGS = {"box": "box-like thing", "cylinder": "cylinder-like thing", "other": "thing"}


def thing(colour: str, shape: str) -> str:
    """'red box-like thing', 'grey thing' (an unknown shape is just a thing)."""
    return f"{colour} {SHAPE_THINGS.get(shape, 'thing')}"


def with_article(name: str) -> str:
    """'a book', 'an apple' (by first letter; good enough for object names)."""
    return ("an " if name[:1].lower() in "aeiou" else "a ") + name


def plural(name: str) -> str:
    """'gnomes', 'boxes', 'paint cans' (regular English plural of the last word)."""
    if name.endswith(("s", "x", "z", "ch", "sh")):
        return name + "es"
    if name.endswith("y") and name[-2:-1] not in tuple("aeiou"):
        return name[:-1] + "ies"
    return name + "s"


def listing(items: Iterable[str]) -> str:
    """'a', 'a and b', 'a, b and c'."""
    items = list(items)
    if len(items) <= 1:
        return "".join(items)
    return ", ".join(items[:-1]) + " and " + items[-1]


def views(n: int) -> str:
    return f"{n} view" if n == 1 else f"{n} views"


def samples(n: int) -> str:
    return f"{n} sample" if n == 1 else f"{n} samples"
