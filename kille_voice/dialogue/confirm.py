"""Asking before acting: names the grammar does not hold, unsure decodes, typos, and
readings that would change what the agent knows (issues 12 A, 13 and 15).

A mixin of ``DialoguePolicy``. Each question leaves one pending value in
``self._pending``; the next tutor turn answers it (``_resolve_question``) or moves on.
Nothing is stored until the tutor has confirmed the name or the reading:

- ``NewName``: a spoken name outside the grammar (``Utterance.new_names``). The speech
  engine's in-grammar stand-in is never used. "Is it called a kettle?"; yes stores the
  guess; a typed or re-spoken name answers it; no (twice, or with no guess at all) asks
  "Please type the name, or spell it."
- A spelled name (``SPELLED``): while the dialogue waits for a name (``awaits_name``) the
  agent also decodes the tutor's speech as letters (asr.spelling) and, when the letters
  win, hands the name they spell (language.spelled_names) in an utterance of engine
  ``SPELLED``. It is always confirmed ("Is it called a kettle?"): yes stores it; no asks
  for it to be spelled once more, and after a second no only for typing. A spelled name
  is never stored without a yes. The dialogue waits for a name (a ``NewName`` with no
  guess) also after "Did you mean box?" / "The object is thought to be a cup." - "No."
  ("... You can also type or spell it.") and, with something in view, after two spoken
  turns in a row were refused (silence and noise aside: policy ``_offer_spelling``).
- ``Question``: a yes/no question whose yes runs a stored action: "Did you say 'this is
  a banana'?" for a decode in the middle confidence band, "Did you mean 'this is a
  book'?" for a typo, "Did you mean 'forget the gnome'?" for a knowledge-changing
  reading the parser is not sure of. No drops it and changes nothing.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, replace
from typing import Callable

from kille_voice.dialogue.acts import normal_name, system_turn
from kille_voice.dialogue.replies import phrase, with_article
from kille_voice.messages import DialogueAct, Intent, ObjectScore, SystemTurn, Utterance, Word

# Slots that name something new (a name the tutor teaches) or something already known.
NAMING_SLOTS = {"learn": ("object",), "relabel": ("object",), "merge": ("target",),
                "rename": ("target",)}
# Intents whose reading changes the store, confirmed when the parser is not sure of them.
# A lesson is one: a free reading of "its a remote control" as "control" (0.64, writer A)
# was stored unasked while the parser's own figures counted it as confirmed. Asking costs
# the tutor a yes on 12 of the 59 right free-text lessons of writers A-M and the dev split
# (the rest read at 0.8 or more; ``kille-voice bench nlu``, parser at 66e3962).
# A relation lesson stores a sample of the two objects in view under the relation read:
# "the haddock are ahint the rocks this time o year" (writer AT) was a relation at 0.92,
# and free readings under 0.8 of relations the tutor did not teach were stored unasked
# until 2026-12-17.
CHANGING = ("learn", "forget", "merge", "rename", "relabel", "relation")
# Answers that change knowledge in some contexts: yes reinforces a recognition or a
# described relation (the agent's own guess, stored on the tutor's word), "that is not what
# I said" and a no after "Ok, I learned ..." take a sample back. Read loosely from free
# text (below confirm_changes_below) they are asked about first, as CHANGING readings are:
# on writers A-Y such readings were mostly not what the writer meant (yes 6 of 16 right,
# "that is not what I said" 9 of 14, no 4 of 24; the rest asides, goodbyes, lessons).
ANSWERS = ("correct", "deny", "wrong")
# Requests that only ask: an unsure decode of one of these is answered at once (unless
# DialogueSettings.confirm_unsure_questions): the answer itself shows what was heard, and
# nothing is stored, so "Did you say 'what is this'?" would only cost the tutor a turn.
QUESTIONS = ("recognize", "where_these", "where_is", "knowledge", "help", "check_relation")


def asks_when_unsure(intent_name: str, confirm_unsure_questions: bool) -> bool:
    """Whether an unsure decode of ``intent_name`` is asked about ("Did you say ...?")
    before it is acted on: every request but a question, and questions too when
    ``confirm_unsure_questions`` (DialogueSettings). ``bench asr`` counts by this."""
    return intent_name not in QUESTIONS or confirm_unsure_questions

# Words a typed answer may carry around the name: "no, a kettle", "it is called a kettle".
_NAME_NOISE = re.compile(r"^(?:(?:no|nope|nah|not)\b[\s,.!]*)?(?:(?:it is|its|it's|this is|"
                         r"that is|i said|i meant|called|it is called|this is called)\s+)*"
                         r"(?:(?:a|an|the)\s+)?")
MAX_NAME_WORDS = 3
# Intent.slots["which"] of a lesson whose name answered a question about this view ("What
# is it called?", "I just learned it as a cup. Is it really a bottle?"): the name is not
# checked against the names given in this scene again.
ANSWERED = "#answered"
# Utterance.engine of a name the tutor spelled; its Utterance.new_names holds
# {SPELLED_SLOT: name}. Spelled names get two tries before only typing is asked for.
SPELLED = "spelled"
SPELLED_SLOT = "spelled"
MAX_SPELLINGS = 2


@dataclass(frozen=True)
class NewName:
    """A name to confirm before ``intent`` is carried out with it in ``slot``."""

    intent: Intent
    slot: str
    guess: str               # "" when the engine had no guess
    view: object
    denials: int = 0
    spellings: int = 0       # spelled names proposed so far (the guess is one, if > 0)
    typing_only: bool = False   # spelled too often: only a typed name is asked for now
    denied: tuple[str, ...] = ()    # spelled names the tutor said no to (not proposed again)


@dataclass(frozen=True)
class Question:
    """A yes/no question: yes runs ``on_yes``; no answers with ``no_key`` (as ``no_act``)."""

    on_yes: Callable[[], SystemTurn]
    no_key: str
    no_act: DialogueAct = DialogueAct.NOT_UNDERSTOOD
    restore: object = None   # the question that was open before this one, kept open
    # "Did you say 'this is a cap'?" about a naming request: a typed name ("kettle",
    # "no, a kettle") answers it with the right name.
    naming: NewName | None = None


def spelled_utterance(name: str, letters: str, seconds: float = 0.0) -> Utterance:
    """The turn of a tutor who spelled ``letters``, read as ``name`` (to be confirmed);
    its text is the letters as heard ("l a m p"), which the agent does not parse."""
    return Utterance(text=" ".join(letters), words=tuple(Word(c, 1.0) for c in letters),
                     confidence=1.0,
                     engine=SPELLED, seconds=seconds, new_names={SPELLED_SLOT: name})


def sure(utterance: Utterance) -> Utterance:
    """``utterance`` once the tutor said yes to "Did you say '...'?": the sentence and every
    word of it confirmed, so that its name is not asked about again ("Did you say book?"
    after yes to "this is a book"). Whether the name sounds like a known one is still
    checked: that question is about the name, not about the hearing."""
    return replace(utterance, unsure=False,
                   words=tuple(replace(w, confidence=1.0) for w in utterance.words))


def typed_name_utterance(name: str) -> Utterance:
    """A confirmed name, as certain as typed text (no "Did you say ...?" again)."""
    return Utterance(text=name, words=tuple(Word(w, 1.0) for w in name.split()),
                     confidence=1.0, engine="typed")


def name_in_answer(text: str, after_no: bool = False) -> str:
    """The name in a short typed answer ("no, a kettle" -> "kettle"); "" if none.
    ``after_no``: the parser read a denial, so only a name after a leading no counts."""
    words = re.sub(r"[^\w\s'-]", " ", text.lower()).strip()
    if after_no and not re.match(r"(?:no|nope|nah|not)\b", words):
        return ""
    rest = _NAME_NOISE.sub("", words, count=1).strip()
    rest = normal_name(rest)
    if not rest or len(rest.split()) > MAX_NAME_WORDS:
        return ""
    if rest in ("yes", "no", "yeah", "nope", "correct", "right", "wrong"):
        return ""
    return rest


def reading(intent: Intent) -> str:
    """The sentence a reading stands for, in the words of the grammar."""
    slots = {k: normal_name(v) for k, v in intent.slots.items()}
    if intent.name == "learn":
        return phrase("reading_learn", a_object=with_article(slots.get("object", "")))
    if intent.name == "relabel":
        return phrase("reading_relabel", a_object=with_article(slots.get("object", "")))
    if intent.name == "forget":
        return phrase("reading_forget", object=slots.get("object", ""))
    if intent.name == "merge":
        return phrase("reading_merge", source=slots.get("source", ""),
                      target=slots.get("target", ""))
    if intent.name == "rename":
        return phrase("reading_rename", source=slots.get("source", ""),
                      a_target=with_article(slots.get("target", "")))
    if intent.name == "relation":
        return phrase("reading_relation", target=slots.get("target", ""),
                      relation=slots.get("relation", ""), landmark=slots.get("landmark", ""))
    if intent.name in ANSWERS:
        return phrase(f"reading_{intent.name}")
    return intent.text


class Confirmations:
    """The questions the policy asks before it acts (see the module docstring)."""

    # -- asking --------------------------------------------------------------------------

    def _question_first(self, intent: Intent | None, utterance: Utterance, view,
                        suggestion: tuple[str, Intent] | None) -> SystemTurn | None:
        """A question to ask before acting on this turn, or None to act on it now."""
        if suggestion is not None and utterance.text.strip():
            # Typed text that reads as nothing, or only loosely: "thsi is a bok".
            sentence, suggested = suggestion
            return self._ask(lambda: self._decide(suggested, typed_name_utterance(sentence),
                                                  view),
                             "not_understood", phrase("confirm_similar", known=f"'{sentence}'"))
        if intent is None:
            return None
        if utterance.unsure and asks_when_unsure(intent.name,
                                                 self.settings.confirm_unsure_questions):
            said = utterance.text or intent.text
            previous, self._pending = self._pending, None
            slots = NAMING_SLOTS.get(intent.name, ())
            naming = NewName(intent, slots[0], "", view) if slots else None
            return self._ask(lambda: self._decide(intent, sure(utterance), view),
                             "not_caught", phrase("confirm_heard", name=f"'{said}'"),
                             restore=previous, naming=naming)
        if utterance.new_names:
            return self._ask_new_names(intent, utterance, view)
        if (intent.name in CHANGING
                and intent.confidence < self.settings.confirm_changes_below):
            return self._ask(lambda: self._act(intent, utterance, view), "change_declined",
                             phrase("confirm_similar", known=f"'{reading(intent)}'"),
                             no_act=DialogueAct.ERROR)
        if (intent.name in ANSWERS and self._answer_changes_knowledge(intent.name)
                and intent.confidence < self.settings.confirm_changes_below):
            return self._ask(self._answer_later(intent, utterance, view), "change_declined",
                             phrase("confirm_similar", known=f"'{reading(intent)}'"),
                             no_act=DialogueAct.ERROR)
        return None

    def loose_yes(self, intent: Intent | None) -> bool:
        """A yes read loosely from free text (below confirm_changes_below): while a
        question is open it is asked about ("Sorry, is that a yes or a no?") instead of
        carrying out what the question proposed, which is mostly a guess of the agent's
        ("Did you mean box?", "Is it called a kettle?")."""
        return (intent is not None and intent.name == "correct"
                and intent.confidence < self.settings.confirm_changes_below)

    def _ask(self, on_yes: Callable[[], SystemTurn], no_key: str, text: str,
             restore: object = None, no_act: DialogueAct = DialogueAct.NOT_UNDERSTOOD,
             naming: NewName | None = None) -> SystemTurn:
        self._pending = Question(on_yes, no_key, no_act, restore, naming)
        return system_turn(DialogueAct.CLARIFY, text)

    def _ask_new_names(self, intent: Intent, utterance: Utterance, view) -> SystemTurn:
        naming = NAMING_SLOTS.get(intent.name, ())
        for slot, guess in utterance.new_names.items():
            if slot not in naming:
                # "forget kettle" with kettle outside the grammar: nothing of that name is
                # known, and the in-grammar stand-in must not be forgotten instead.
                return system_turn(DialogueAct.ERROR, phrase(
                    "unknown_name", name=normal_name(guess) or "that"))
        slot, guess = next(iter(utterance.new_names.items()))
        return self._ask_name(NewName(intent, slot, normal_name(guess), view))

    def awaits_name(self) -> bool:
        """Whether the open question asks for a name (not yes or no): then the tutor may
        also spell it, and the agent decodes spoken turns as letters too."""
        pending = self._pending
        return isinstance(pending, NewName) and not pending.guess and not pending.typing_only

    def denied_names(self) -> tuple[str, ...]:
        """The spelled names denied so far for the name asked for: a second spelling that
        reads the same letters proposes the next nearest word instead."""
        pending = self._pending
        return pending.denied if isinstance(pending, NewName) else ()

    def _ask_name(self, pending: NewName) -> SystemTurn:
        """Ask about the guess; after one no, for the name again; after two (or with no
        guess at all), for typing or spelling it: a third mishearing would only try the
        tutor. A spelled guess is always asked about; after its second no, only typing."""
        self._pending = pending
        if pending.guess and (pending.denials < 2 or pending.spellings):
            return system_turn(DialogueAct.CLARIFY,
                               phrase("confirm_new_name", a_name=with_article(pending.guess)),
                               [ObjectScore(pending.guess, 0.0)])
        if pending.typing_only:
            return system_turn(DialogueAct.ASK_NAME, phrase("type_name_only"))
        if pending.spellings:
            return system_turn(DialogueAct.ASK_NAME, phrase("spell_again"))
        if pending.denials == 1:
            return system_turn(DialogueAct.ASK_NAME, phrase("ask_name_again"))
        return system_turn(DialogueAct.ASK_NAME, phrase("type_name"))

    # -- answers -------------------------------------------------------------------------

    def _resolve_question(self, pending, intent: Intent | None, utterance: Utterance,
                          view) -> SystemTurn | None:
        """The answer to a pending Question or NewName; None: the tutor moved on."""
        name = intent.name if intent is not None else None
        typed = utterance.engine == "typed"
        loose = intent is None or name == "deny" or (
            intent.confidence < self.settings.confirm_changes_below)
        if isinstance(pending, Question):
            if name == "correct":
                self._pending = pending.restore
                return pending.on_yes()
            if pending.naming is not None and typed and loose:
                said = name_in_answer(utterance.text, after_no=name == "deny")
                if said:
                    self._pending = pending.restore
                    return self._with_name(pending.naming, said)
            if name == "deny" and pending.naming is not None:
                # "Did you say 'this is a cap'?" - "No.": the name was misheard; ask for
                # it (said again, typed or spelled) for the same request and view.
                return self._ask_name(replace(pending.naming, guess="", denials=1))
            if name == "deny":
                self._pending = pending.restore
                return system_turn(pending.no_act, phrase(pending.no_key))
            return None
        if utterance.engine == SPELLED:
            return self._on_spelled(pending, utterance)
        if name == "correct" and pending.guess and (pending.denials < 2 or pending.spellings):
            return self._with_name(pending, pending.guess)
        if name == "deny" and pending.guess and pending.spellings:
            # A spelled name denied: spell it once more, then type it.
            again = pending.spellings < MAX_SPELLINGS
            return self._ask_name(replace(pending, guess="", denials=max(pending.denials, 1),
                                          typing_only=not again,
                                          denied=pending.denied + (pending.guess,)))
        if utterance.new_names and name in ("learn", "relabel"):
            # Said again, and again outside the grammar: ask about the new guess.
            guess = normal_name(next(iter(utterance.new_names.values())))
            return self._ask_name(replace(pending, guess=guess))
        if name in ("learn", "relabel") and intent.slots.get("object"):
            said = normal_name(intent.slots["object"])
            if typed:
                return self._with_name(pending, said)
            # Re-spoken with a name the grammar holds: the usual checks (a low confidence
            # still asks "Did you say box?") before it is stored.
            self._pending = None
            retry = Intent(pending.intent.name, _answered(pending.intent.name, {
                **pending.intent.slots, pending.slot: said}),
                           intent.confidence, intent.text)
            return self._act(retry, utterance, pending.view)
        if typed and loose:
            said = name_in_answer(utterance.text, after_no=name == "deny")
            if said:
                return self._with_name(pending, said)
        if name == "deny" and pending.guess:
            return self._ask_name(replace(pending, guess="", denials=pending.denials + 1))
        if intent is None and not typed:
            return self._ask_name(replace(pending, guess="", denials=2))
        return None   # a no to "What is it called?" or another request: the tutor moved on

    def _on_spelled(self, pending: NewName, utterance: Utterance) -> SystemTurn:
        """A spelled name while a name was asked for: ask "Is it called a kettle?"."""
        name = normal_name(utterance.new_names.get(SPELLED_SLOT, ""))
        if not name or pending.typing_only:
            return self._ask_name(replace(pending, guess=""))
        return self._ask_name(replace(pending, guess=name, spellings=pending.spellings + 1))

    def _with_name(self, pending: NewName, name: str) -> SystemTurn:
        """Carry out the pending request with the confirmed name in its slot."""
        self._pending = None
        intent = Intent(pending.intent.name, _answered(pending.intent.name, {
            **pending.intent.slots, pending.slot: name}),
                        1.0, pending.intent.text)
        return self._act(intent, typed_name_utterance(name), pending.view)


def _answered(intent_name: str, slots: dict) -> dict:
    """A lesson's slots marked as a name given in answer (``ANSWERED``), unless the region
    meant is already picked ("#2")."""
    return {**slots, "which": ANSWERED} if intent_name == "learn" and "which" not in slots \
        else slots
