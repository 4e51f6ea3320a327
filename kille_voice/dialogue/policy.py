"""The dialogue policy: from what the tutor meant and what the camera sees, to a reply.

One method per request of the thesis (section 3.3) plus the repairs of issue 4. Every reply
is a ``SystemTurn`` carrying one ``DialogueAct``; wording comes from ``replies``. Input that
cannot be acted on gets an honest answer and changes nothing in the store.

State kept between turns (all of it small and in memory; knowledge itself is in the store):
  - the last recognition (what "correct" reinforces, what "no" rejects),
  - the last relation described (what "correct" reinforces for relations),
  - one open question and what it is about: a name to confirm ("Did you say box?") with
    the view it was said about, "Which one do you mean?" with the view and the candidate
    regions (dialogue.reference), a name outside the grammar ("Is it called a kettle?"),
    or a yes/no whose yes carries out a request (dialogue.confirm),
  - how many spoken turns in a row the engine refused (after two, with something in
    view, the agent says once that a new name can be typed or spelled),
  - which region got which name in the current scene (never two names without asking),
  - what "that is not what I said" took back, so "I said a gnome" relearns that view,
  - when the agent last took the initiative (at most one unsolicited question every
    ``settings.initiative_every`` turns), and which names it has asked to see the other
    side of, or found already seen all round (each asked about once a session).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any, Callable, Sequence

from kille_voice.dialogue import reference, replies
from kille_voice.dialogue.acts import error, normal_name, not_understood, system_turn
from kille_voice.dialogue.confirm import (ANSWERED, NAMING_SLOTS, Confirmations, NewName,
                                          Question)
from kille_voice.dialogue.repair import NameCheck, check_name
from kille_voice.dialogue.replies import error_reply, listing, phrase, plural, with_article
from kille_voice.dialogue.scene import (SeenObject, StoreRecognizer, StoreRelations,
                                        appearance_meta, central_features, central_index,
                                        central_views, min_keypoints, view_regions)
from kille_voice.dialogue.settings import DialogueSettings
from kille_voice.dialogue.spatial import Described, SpatialRequests
from kille_voice.errors import KilleError
from kille_voice.events import EventCallback, ignore, stage_events
from kille_voice.messages import (LOW_CONFIDENCE, NOT_SPEECH, SILENCE, DialogueAct, Features,
                                  Intent, ObjectScore, Stage, SystemTurn, Utterance)
from kille_voice.perception.describe import describe_region
from kille_voice.perception.views import (ViewSettings, relative_turn, select_view_indices,
                                          side_coverage)

# Spoken turns refused in a row after which a name the grammar cannot hold is suspected:
# the agent says once that it may be typed or spelled, and listens for letters next.
REFUSALS_BEFORE_SPELLING = 2
# Naming sentences ("this is a ...", "i said a ...") refused in a row as too unsure, after
# which the last one is taken with its name unknown: the dialogue asks for the name itself
# (typed or spelled) instead of "Could you say it again?" once more, since a name the
# grammar cannot hold fails every repetition.
REFUSED_NAMINGS_BEFORE_ASKING = 2


def _refused_speech(utterance: Utterance, rejection: str | None) -> bool:
    """A spoken turn the engine refused that was speech (not silence or voiceless noise)."""
    return (rejection is not None and rejection not in NOT_SPEECH
            and not utterance.text.strip())


@dataclass(frozen=True)
class _Pending:
    """A name waiting for the tutor's yes or no, with the view it was said about."""

    check: NameCheck
    features: tuple[Features, ...]
    view_meta: dict
    view: Any = None


@dataclass(frozen=True)
class _Choice:
    """"Which one do you mean?": the learn request waiting for the tutor's pick."""

    intent: Intent
    utterance: Utterance
    view: Any
    candidates: tuple[int, ...]


@dataclass(frozen=True)
class _Learned:
    """What the last learning act of this session stored: "that is not what I said" and
    "I said a book" undo or move exactly these samples (several for one presentation)."""

    name: str
    ids: tuple[int, ...]
    features: tuple[Features, ...]
    view_meta: dict


def _view_metas(meta: dict, count: int) -> list[dict]:
    """Each stored view's metadata: ``meta`` itself, but a presentation's ``appearances``
    (one per view, perception.describe.Appearance) go one to each view's own metadata."""
    appearances = meta.get("appearances")
    if not isinstance(appearances, list) or len(appearances) != count:
        return [{k: v for k, v in meta.items() if k != "appearances"}] * count
    shared = {k: v for k, v in meta.items() if k not in ("appearances", "appearance")}
    return [{**shared, **own} for own in appearances]


# "A bit": a view this far beyond every stored view of its object is asked to be turned
# back ("Could you turn the book a bit to the left?"). The rotation protocol's views 30
# degrees past the last one shown are where the matcher starts to miss (README, Perception).
TURN_BACK_DEGREES = 15.0
# The newest stored views of a name compared for it (a relative turn costs ~1 ms a view).
MAX_TURN_VIEWS = 12

# Turns after which "no" means "what you just stored is wrong".
_STORING_ACTS = (DialogueAct.LEARNED, DialogueAct.REINFORCED, DialogueAct.RELABELED)


class DialoguePolicy(SpatialRequests, Confirmations):
    """Decides the system's turn; the only component that changes the store in a dialogue.

    store: a KnowledgeStore. matcher: a factory for the object recogniser (default
    perception.match.ObjectMatcher); relation_model: a factory for the relation model
    (default perception.relations.RelationModel). events: one callback for start/end/error
    events of the dialogue, perception and knowledge stages. vocabulary: a callable giving
    the names the grammar starts with (typed typos of them are asked about).
    """

    def __init__(self, store, settings: DialogueSettings = DialogueSettings(), *,
                 matcher: Callable[[], Any] | None = None,
                 relation_model: Callable[[], Any] | None = None,
                 events: EventCallback = ignore,
                 vocabulary: Callable[[], Sequence[str]] = tuple) -> None:
        self.store = store
        self.settings = settings
        # The names the grammar starts with, read when a typed name is checked for typos.
        self._vocabulary = vocabulary
        self._events = events
        self._recognizer = StoreRecognizer(store, matcher)
        self._relations = StoreRelations(store, relation_model)
        self._turns = 0
        self._last_initiative = -settings.initiative_every
        # Names asked "Could you show me the back of ...?" or whose views already cover
        # their sides: never asked (or their views compared) again this session.
        self._sides_settled: set[str] = set()
        # The one open question: a name check, a choice of object, a new name, a yes/no.
        self._pending: _Pending | _Choice | NewName | Question | None = None
        self._scene_names = reference.SceneNames()
        # What "that is not what I said" took back: "I said a gnome" relearns this view.
        self._unlearned: _Learned | None = None
        self._suggestion: tuple[str, Intent] | None = None
        self._recognized: SeenObject | None = None
        self._described: Described | None = None
        self._noticed: tuple[str, ...] | None = None
        self._learned: _Learned | None = None
        self._presentation: list = []
        self._rejection: str | None = None
        self._refusals = 0             # spoken turns refused in a row (NOT_SPEECH aside)
        self._refused_namings = 0      # of them, naming sentences too unsure (take_refusal)
        self._last_act: DialogueAct | None = None
        self.finished = False

    # ------------------------------------------------------------------ entry points

    def greet(self) -> SystemTurn:
        turn = system_turn(DialogueAct.GREET, phrase("greet"))
        with stage_events(self._events, Stage.DIALOGUE, intent=None, trigger="start") as end:
            end.update(act=turn.act.value, text=turn.text, reply=turn.reply)
        return turn

    def respond(self, intent: Intent | None, utterance: Utterance, view=None,
                presentation: Sequence = (), rejection: str | None = None,
                suggestion: tuple[str, Intent] | None = None) -> SystemTurn:
        """The system's reply to one tutor turn, seen together with the current view.

        ``presentation``: the recent SceneViews of the object being presented, oldest first
        (see dialogue.scene.Presentation); learning keeps a few diverse ones of them and
        recognition averages the last ``settings.recognition_frames``. Empty: ``view`` only.
        ``rejection``: why the speech engine returned no text (its ``last_rejection``):
        silence is "I didn't hear anything", other sounds are "I didn't catch that".
        ``suggestion``: for text the parser could not read, the nearest grammar sentence and
        its reading ("thsi is a bok" -> "this is a book"); the agent asks "Did you mean ...?".
        """
        self._turns += 1
        self._presentation = list(presentation)
        self._rejection = rejection
        refused = _refused_speech(utterance, rejection)
        self._refusals = self._refusals + 1 if refused else 0
        if not refused:
            self._refused_namings = 0
        self._suggestion = suggestion
        self._scene_names.follow(view)
        with stage_events(self._events, Stage.DIALOGUE,
                          intent=intent.name if intent else None, text=utterance.text) as end:
            try:
                turn = self._decide(intent, utterance, view)
            except KilleError as exc:
                # The store refused (locked, full...) or the scene cannot be used: the
                # dialogue's sentence for the error's code is the honest answer (the
                # error's own sentence when the code has none); nothing was half-done.
                turn = system_turn(DialogueAct.ERROR, error_reply(exc) or str(exc))
                end.update(code=exc.code.value)
            end.update(act=turn.act.value, text=turn.text, reply=turn.reply)
        self._last_act = turn.act
        return turn

    def take_refusal(self, utterance: Utterance, rejection: str | None,
                     candidate: tuple[str, Intent] | None = None
                     ) -> tuple[Utterance, str | None]:
        """A spoken turn before it is parsed: as it came, or, at the second naming sentence
        in a row refused as too unsure (``candidate``: the refused sentence and its grammar
        reading, the engine's ``last_candidate``), that sentence with its name unknown
        (``Utterance.new_names``), so that the dialogue asks for the name to be typed or
        spelled (confirm.py) and stores nothing yet. The count is the policy's, beside
        ``_refusals``: ``respond`` clears it at any turn that is not a refused one."""
        naming = (rejection == LOW_CONFIDENCE and candidate is not None
                  and candidate[1].name in ("learn", "relabel")
                  and _refused_speech(utterance, rejection))
        self._refused_namings = self._refused_namings + 1 if naming else 0
        if self._refused_namings < REFUSED_NAMINGS_BEFORE_ASKING:
            return utterance, rejection
        self._refused_namings = 0
        text, reading = candidate
        return replace(utterance, text=text, in_grammar=True, unsure=False,
                       new_names={NAMING_SLOTS[reading.name][0]: ""}), None

    def notice(self, view) -> SystemTurn | None:
        """An unsolicited question when a new scene of known objects appears (Table 1).

        Asks once per arrangement of names, and only within the initiative budget.
        """
        if not self.settings.ask_when_shown:
            return None
        if len(view_regions(view)) < 2:
            self._noticed = None
            return None
        seen = self._see(view)
        names = tuple(sorted(s.name for s in seen if s.name))
        if len(seen) < 2 or len(names) != len(seen) or len(set(names)) < 2:
            self._noticed = None
            return None
        if names == self._noticed or not self._may_take_initiative():
            return None
        self._noticed = names
        self._took_initiative()
        turn = self._ask_relation(seen)
        with stage_events(self._events, Stage.DIALOGUE, intent=None, trigger="scene") as end:
            end.update(act=turn.act.value, text=turn.text, reply=turn.reply)
        return turn

    # ------------------------------------------------------------------ dispatch

    def _decide(self, intent: Intent | None, utterance: Utterance, view) -> SystemTurn:
        # An unsure "yes" or "no" still answers the open question: asking "Did you say
        # 'yes'?" about the answer to "Did you say 'this is a book'?" would never end.
        answers = intent is not None and intent.name in ("correct", "deny")
        open_question = self._pending
        if self.loose_yes(intent) and (isinstance(open_question, (Question, _Pending)) or (
                isinstance(open_question, NewName) and open_question.guess)):
            return system_turn(DialogueAct.CLARIFY, phrase("yes_or_no"))    # still open
        if self._pending is not None and (answers or not utterance.unsure):
            pending, self._pending = self._pending, None
            if isinstance(pending, (Question, NewName)):
                turn = self._resolve_question(pending, intent, utterance, view)
            elif isinstance(pending, _Choice):
                turn = self._resolve_choice(pending, intent, utterance, view)
            else:
                turn = self._resolve_pending(pending, intent, utterance, view)
            if turn is not None:
                return turn
        suggestion, self._suggestion = self._suggestion, None
        question = self._question_first(intent, utterance, view, suggestion)
        if question is not None:
            return question
        return self._act(intent, utterance, view)

    def _act(self, intent: Intent | None, utterance: Utterance, view) -> SystemTurn:
        """Carry out a request that needs no (more) confirming."""
        if intent is None:
            if utterance.text.strip():
                key = "not_understood"
            elif self._rejection in (None, SILENCE):
                key = "not_heard"
            elif self._refusals >= REFUSALS_BEFORE_SPELLING and view_regions(view):
                return self._offer_spelling(view)
            else:
                key = "not_caught"
            return system_turn(DialogueAct.NOT_UNDERSTOOD, phrase(key))
        handler = getattr(self, f"_on_{intent.name}")
        return handler(intent, utterance, view)

    # ------------------------------------------------------------------ objects

    def _offer_spelling(self, view) -> SystemTurn:
        """Speech refused twice in a row with something in view: perhaps "this is a kettle"
        with a name the grammar cannot hold, which no repetition mends. Said once; the next
        turn may then name what is in view, said, typed or spelled (``awaits_name``), and is
        confirmed before anything is stored; any other request simply goes ahead."""
        self._refusals = 0
        self._pending = NewName(Intent("learn", {}, 1.0, ""), "object", "", view, denials=1)
        return system_turn(DialogueAct.ASK_NAME, phrase("offer_spelling"))

    def _on_learn(self, intent: Intent, utterance: Utterance, view) -> SystemTurn:
        name = normal_name(intent.slots.get("object"))
        if not name:
            return not_understood()
        if len(view_regions(view)) >= 2:
            meant = self._meant_region(intent, name, utterance, view)
            if isinstance(meant, SystemTurn):
                return meant
            presented = self._region_features(view, meant)
        else:
            presented = self._presented(view)
        if isinstance(presented, SystemTurn):
            return presented
        return self._learn_checked(name, presented, intent, utterance, view)

    def _named_otherwise_here(self, name: str, intent: Intent, utterance: Utterance,
                              view) -> SystemTurn | None:
        """With one object in view that was given another name in this scene ("this is a
        cup", then "this is a bottle" without a new object shown): ask before the view is
        stored under a second name (issue 12 B: never two names for one region in one
        scene unasked; both were stored). Yes moves the views the last lesson stored to the
        new name when that lesson named it, as "I said a bottle" would, so the old name
        keeps no wrong sample; no changes nothing."""
        index = central_index(view)
        old = self._scene_names.name_of(view.regions[index], view.features[index])
        if old is None or old == name:
            return None
        learned = self._learned
        relearn = Intent("learn", {"object": name, "which": ANSWERED}, 1.0, intent.text)

        def rename_the_view() -> SystemTurn:
            if learned is not None and learned is self._learned and learned.name == old:
                return self._on_relabel(Intent("relabel", {"object": name}, 1.0, intent.text),
                                        utterance, view)
            return self._on_learn(relearn, utterance, view)

        return self._ask(rename_the_view, "change_declined",
                         phrase("region_named_other", side="it", a_old=with_article(old),
                                a_name=with_article(name)), no_act=DialogueAct.ERROR)

    def _learn_checked(self, name: str, presented: tuple, intent: Intent,
                       utterance: Utterance, view) -> SystemTurn:
        """Store ``presented`` (features, meta) as ``name`` unless the name needs a question
        first: heard unsurely, sounding like a known one or a typo of one, and then, with one
        object in view, given another name in this scene already (``_named_otherwise_here``;
        after the name's own question, so "boox" is asked "Did you mean box?" first)."""
        features, meta = presented
        check = check_name(name, utterance, self._known(), self.settings,
                           self._vocabulary() if utterance.engine == "typed" else ())
        if check is not None:
            self._pending = _Pending(check, features, meta, view)
            key = "confirm_heard" if check.kind == "heard" else "confirm_similar"
            return system_turn(DialogueAct.CLARIFY,
                               phrase(key, name=check.suggestion, known=check.suggestion),
                               [ObjectScore(check.suggestion, check.confidence)])
        if len(view_regions(view)) < 2 and intent.slots.get("which") != ANSWERED:
            asked = self._named_otherwise_here(name, intent, utterance, view) or \
                self._recognised_otherwise(name, intent, utterance, view)
            if asked is not None:
                return asked
        return self._learn(name, features, meta, DialogueAct.LEARNED, "learned")

    def _recognised_otherwise(self, name: str, intent: Intent, utterance: Utterance,
                              view) -> SystemTurn | None:
        """With one object in view that the recogniser is sure of as another known object
        (enough views, a clear margin: no "Could you show me more?"), a spoken name of
        another object is asked about before the view is stored under it: a name heard
        wrong and a sure recognition disagree, and one of the two names would be wrong
        knowledge (rule 1). Known names too: "this is a box" heard as "this is a book" is
        the grammar's likeliest confusion, and it stored the box's view as the book. Yes
        learns it; no changes nothing. A typed name is the tutor's own word and is stored
        as the thesis's dialogues do (section 3.3 names a book "gnome" on purpose)."""
        if utterance.engine == "typed":
            return None
        seen = next((s for s in self._see(view) if s.index == central_index(view)), None)
        if seen is None or seen.name is None or seen.name == name or self._unsure(seen):
            return None
        relearn = Intent("learn", {"object": name, "which": ANSWERED}, 1.0, intent.text)
        return self._ask(lambda: self._on_learn(relearn, utterance, view), "change_declined",
                         phrase("recognised_other", old=seen.name, a_name=with_article(name)),
                         no_act=DialogueAct.ERROR)

    # ------------------------------------------------------------------ which object

    def _meant_region(self, intent: Intent, name: str, utterance: Utterance,
                      view) -> int | SystemTurn:
        """The region "this is NAME" is about, with several in view, or a question.

        The tutor's pick ("the left one is a cup") first; else the one region already known
        (or named in this scene) as NAME - another view of it; else the only region not
        known yet. Otherwise the agent asks which one, rather than guessing.
        """
        regions = view.regions
        floor = min_keypoints()
        candidates = tuple(i for i, f in enumerate(view.features) if len(f) >= floor)
        if not candidates:
            return error("too_little_detail")
        which = normal_name(intent.slots.get("which"))
        if which == ANSWERED:
            which = ""           # a name given in answer; the region is still to be found
        if which.startswith("#") and which[1:].isdigit():      # picked earlier this turn
            return int(which[1:]) if int(which[1:]) in candidates else error("too_little_detail")
        if which:
            index = reference.resolve(which, regions, candidates, self._reference_point(view))
            if index is None:
                return self._ask_choice(intent, utterance, view, candidates, unclear=True)
            return self._check_region(index, name, intent, utterance, view)
        seen = {s.index: s for s in self._see(view)}
        called = {i: self._scene_names.name_of(regions[i], view.features[i]) or seen[i].name
                  for i in candidates}
        same = [i for i in candidates if called[i] == name]
        if len(same) == 1:
            return same[0]
        unknown = [i for i in candidates if called[i] is None]
        if len(unknown) == 1 and not same:
            return unknown[0]
        return self._ask_choice(intent, utterance, view, candidates)

    def _reference_point(self, view) -> int | None:
        """The region "the other one" is other than: the one named last in this scene, else
        the only one recognised (a cup known from before beside something new)."""
        named = self._scene_names.last_named(view)
        if named is not None:
            return named
        known = [s.index for s in self._see(view) if s.name]
        return known[0] if len(known) == 1 and len(view.regions) == 2 else None

    def _ask_choice(self, intent: Intent, utterance: Utterance, view,
                    candidates: tuple[int, ...], unclear: bool = False) -> SystemTurn:
        self._pending = _Choice(intent, utterance, view, candidates)
        text = reference.choice_question(view.regions, candidates)
        if unclear:
            text = f"{phrase('cannot_choose')} {text}"
        return system_turn(DialogueAct.CLARIFY, text,
                           reply="cannot_choose" if unclear else "which_one")

    def _check_region(self, index: int, name: str, intent: Intent, utterance: Utterance,
                      view) -> int | SystemTurn:
        """``index``, unless that region already has another name in this scene: then ask
        (a region is never stored under two names in one scene without asking)."""
        region = view.regions[index]
        old = self._scene_names.name_of(region, view.features[index])
        if old is None or old == name:
            return index
        order = reference.left_to_right(view.regions)
        side = reference.position_word(order.index(index), len(order))
        learn = Intent("learn", {"object": name, "which": f"#{index}"}, 1.0, intent.text)

        def relearn() -> SystemTurn:
            # Asked and confirmed: the region is NAME now.
            self._scene_names.remember(region.centroid_mm, view.features[index], name)
            return self._act(learn, utterance, view)

        return self._ask(relearn, "change_declined",
                         phrase("region_named_other", side=side, a_old=with_article(old),
                                a_name=with_article(name)), no_act=DialogueAct.ERROR)

    def _resolve_choice(self, pending: _Choice, intent: Intent | None, utterance: Utterance,
                        view) -> SystemTurn | None:
        """The answer to "Which one do you mean?"; None: the tutor moved on."""
        if intent is None or intent.name != "choose":
            return None
        which = normal_name(intent.slots.get("which"))
        regions = pending.view.regions
        index = reference.resolve(which, regions, pending.candidates,
                                  self._reference_point(pending.view))
        if index is None:
            return self._ask_choice(pending.intent, pending.utterance, pending.view,
                                    pending.candidates, unclear=True)
        name = normal_name(pending.intent.slots.get("object"))
        checked = self._check_region(index, name, pending.intent, pending.utterance,
                                     pending.view)
        if isinstance(checked, SystemTurn):
            return checked
        learn = Intent("learn", {"object": name, "which": f"#{index}"}, 1.0,
                       pending.intent.text)
        return self._act(learn, pending.utterance, pending.view)

    def _on_choose(self, intent: Intent, utterance: Utterance, view) -> SystemTurn:
        return error("nothing_to_choose")

    def _region_features(self, view, index: int) -> tuple[tuple[Features, ...], dict] | SystemTurn:
        region, features = view.regions[index], view.features[index]
        if len(features) < min_keypoints():
            return error("too_little_detail")
        meta = {"bbox": [int(v) for v in region.bbox],
                "centroid_mm": [float(v) for v in region.centroid_mm],
                "regions": len(view.regions), "region": int(index),
                **appearance_meta(view.frame, region, features)}
        return (features,), meta

    def _on_recognize(self, intent: Intent, utterance: Utterance, view) -> SystemTurn:
        regions = view_regions(view)
        if not regions:
            return error("nothing_in_view")
        if len(regions) >= 2:
            return self._recognize_scene(self._see(view, back_guess=True), view.regions)
        only = self._see_presented(view)
        if only.recognition is None:
            return error("too_little_detail")
        ranked = only.recognition.ranked[:3]
        if only.name is None and only.back_guess is not None:
            # Not an instance match, so said as a guess; "correct" stores this view under
            # the guessed name (as after a recognition), "no" asks for the name.
            self._recognized = only
            return system_turn(DialogueAct.UNKNOWN,
                               phrase("back_guess", name=only.back_guess), ranked,
                               reply="back_guess")
        if only.name is None:
            self._recognized = None
            kind = only.recognition.looks_like
            described = self._described_unknown(view, only)
            if kind and described:
                return system_turn(DialogueAct.UNKNOWN,
                                   phrase("unknown_coloured_looks_like", colour=described[0],
                                          a_kind=with_article(kind)), ranked)
            if kind:
                return system_turn(DialogueAct.UNKNOWN,
                                   phrase("unknown_looks_like", a_kind=with_article(kind)), ranked)
            if described:
                return system_turn(DialogueAct.UNKNOWN,
                                   phrase("unknown_described",
                                          a_thing=with_article(replies.thing(*described))), ranked)
            return system_turn(DialogueAct.UNKNOWN, phrase("unknown"), ranked)
        self._recognized = only
        text = phrase("recognized", a_name=with_article(only.name))
        if self._unsure(only) and self._may_take_initiative():
            self._took_initiative()
            direction = self._turn_back(only)
            if direction is not None:
                ask = phrase("ask_turn", name=only.name, direction=direction)
                return system_turn(DialogueAct.ASK_MORE_SAMPLES, f"{text} {ask}", ranked,
                                   reply="ask_turn")
            return system_turn(DialogueAct.ASK_MORE_SAMPLES,
                               f"{text} {phrase('ask_more', name=only.name)}", ranked,
                               reply="ask_more")
        return system_turn(DialogueAct.RECOGNIZED, text, ranked)

    def _turn_back(self, seen: SeenObject) -> str | None:
        """"left" or "right": which way to turn the object so the view comes nearer its
        stored views, when it is known well enough but wins by a small margin and lies
        ``TURN_BACK_DEGREES`` or more beyond every stored view on one side (issue 14.1:
        "turn it a bit to the left"); None otherwise ("Could you show me more of ...?").

        ``perception.views.relative_turn`` measures the turn about the vertical axis from a
        stored view to this one; positive is clockwise seen from above, the side facing the
        camera moving to the tutor's right (the tutor faces the camera): an object turned
        right since its stored views is asked to turn a bit to the left."""
        counts = {o.name: o.samples for o in self.store.objects()}
        if seen.name is None or counts.get(seen.name, 0) < self.settings.min_samples:
            return None
        stored = [s.features for s in self.store.samples(seen.name)][-MAX_TURN_VIEWS:]
        turns = [t for t in (relative_turn(f, seen.features) for f in stored) if t is not None]
        if not turns:
            return None
        if min(turns) >= TURN_BACK_DEGREES:
            return "left"
        if max(turns) <= -TURN_BACK_DEGREES:
            return "right"
        return None

    def _described_unknown(self, view, seen: SeenObject) -> tuple[str, str] | None:
        """(colour name, shape) of an object the agent does not know, from the pixels in
        its mask and its keypoints' depth (perception.describe), for "it is a red box-like
        thing". Only for a presented object (several frames, as live): an answer about one
        still picture keeps the thesis's "I don't know what this is." (tests/scripts/)."""
        if len(self._presented_frames(view, self._presentation)) < 2:
            return None
        described = describe_region(view.frame, seen.region, seen.features.points_mm)
        if described is None or described.colour_name is None:
            return None
        return described.colour_name, described.shape

    def _on_correct(self, intent: Intent, utterance: Utterance, view) -> SystemTurn:
        if self._described is not None:
            d, self._described = self._described, None
            self._add_relation(d.relation, d.target, d.landmark, d.vector)
            return system_turn(DialogueAct.REINFORCED,
                               phrase("relation_reinforced", target=d.target, relation=d.relation,
                               landmark=d.landmark),
                               [ObjectScore(d.target, 1.0), ObjectScore(d.landmark, 1.0)],
                               d.relation)
        if self._recognized is None:
            return error("nothing_to_confirm")
        seen, self._recognized = self._recognized, None
        meta = {"bbox": list(map(int, seen.region.bbox)), "centroid_mm": list(seen.centre),
                "how": "reinforced", **appearance_meta(seen.frame, seen.region, seen.features)}
        # the name recognised, or the back guess the tutor has just confirmed
        return self._learn(seen.name or seen.back_guess, (seen.features,), meta,
                           DialogueAct.REINFORCED, "learned")

    def _answer_changes_knowledge(self, intent_name: str) -> bool:
        """Whether a yes, a no or "that is not what I said" now would change the store (see
        confirm.ANSWERS): what ``_on_correct``, ``_on_deny`` and ``_on_wrong`` would do."""
        if intent_name == "correct":
            return self._described is not None or self._recognized is not None
        if intent_name == "deny":
            return self._no_takes_back_lesson()
        return self._learned is not None or self._last_stored() is not None

    def _no_takes_back_lesson(self) -> bool:
        """"Ok, I learned boss." - "No.": a no right after a lesson takes it back."""
        return self._last_act in _STORING_ACTS and self._learned is not None

    def _answer_later(self, intent: Intent, utterance: Utterance,
                      view) -> Callable[[], SystemTurn]:
        """What a yes to "Did you mean 'no'?" (or 'yes', 'that is not what I said')
        carries out: the answer as it would have been taken before the question came
        between (a no after "Ok, I learned book." still takes the book back)."""
        last_act = self._last_act

        def answer() -> SystemTurn:
            self._last_act = last_act
            return self._act(intent, utterance, view)
        return answer

    def _on_deny(self, intent: Intent, utterance: Utterance, view) -> SystemTurn:
        if self._no_takes_back_lesson():
            # take it back, as "that is not what I said"
            turn = self._on_wrong(intent, utterance, view)
            if turn.act is DialogueAct.UNLEARNED:
                # The answer ("a gnome", typed or said) relabels the view just taken back.
                self._pending = NewName(Intent("relabel", {}, 1.0, ""), "object", "", view,
                                        denials=1)
                return system_turn(turn.act, phrase("unlearned_ask"), turn.objects)
            return turn
        if self._recognized is not None:
            self._recognized = None
            # "The object is thought to be a cup." - "No.": the answer names this view,
            # said, typed or spelled (awaits_name), as after "Did you say box?" - "No.".
            self._pending = NewName(Intent("learn", {}, 1.0, ""), "object", "", view,
                                    denials=1)
            return system_turn(DialogueAct.ASK_NAME, phrase("ask_name_after_no"))
        if self._described is not None:
            self._described = None
            return system_turn(DialogueAct.ASK_RELATION, phrase("ask_where"))
        return error("nothing_to_deny")

    def _on_wrong(self, intent: Intent, utterance: Utterance, view) -> SystemTurn:
        learned, self._learned = self._learned, None
        if learned is None:
            learned = self._last_stored()
        if learned is None:
            return error("nothing_to_unlearn")
        # Exactly what this session stored last (even if another process learned since), or
        # in a new session the last sample in the store (the thesis's behaviour).
        with stage_events(self._events, Stage.KNOWLEDGE, op="unlearn",
                          samples=list(learned.ids)) as end:
            for sample_id in learned.ids:
                self.store.unlearn(sample_id)
            end["name"] = name = learned.name
        # "I said a gnome" next relearns THIS view (the thesis's relearn), never another
        # object's sample: relabel_last would now find the sample before it.
        self._unlearned = learned
        if "centroid_mm" in learned.view_meta:
            self._scene_names.forget(learned.view_meta["centroid_mm"], learned.features[-1])
        self._recognized = None
        return system_turn(DialogueAct.UNLEARNED, phrase("unlearned"), [ObjectScore(name, 0.0)])

    def _on_relabel(self, intent: Intent, utterance: Utterance, view) -> SystemTurn:
        name = normal_name(intent.slots.get("object"))
        if not name:
            return not_understood()
        learned, self._learned = self._learned, None
        unlearned, self._unlearned = self._unlearned, None
        if learned is not None:
            # Exactly the views this session stored last (several for a presentation; never
            # a sample another process learned since): store them under the new name first,
            # then drop the old ones, so an interruption can leave a duplicate, never a loss.
            turn = self._learn(name, learned.features, learned.view_meta,
                               DialogueAct.RELABELED, "learned")
            with stage_events(self._events, Stage.KNOWLEDGE, op="unlearn",
                              samples=list(learned.ids)):
                for sample_id in learned.ids:
                    self.store.unlearn(sample_id)
            return turn
        if unlearned is not None:
            # "That is not what I said." - "I said a gnome.": the view just taken back.
            return self._learn(name, unlearned.features, unlearned.view_meta,
                               DialogueAct.RELABELED, "learned")
        with stage_events(self._events, Stage.KNOWLEDGE, op="relabel_last", name=name) as end:
            old = self.store.relabel_last(name)
            end["old"] = old
        if old is None:
            return error("nothing_to_relabel")
        self._recognized = None
        return system_turn(DialogueAct.RELABELED, phrase("learned", name=name),
                           [ObjectScore(name, 1.0)])

    def _on_forget(self, intent: Intent, utterance: Utterance, view) -> SystemTurn:
        name = normal_name(intent.slots.get("object"))
        # Also a name whose views are all gone but which relation samples still mention.
        if not name or name not in self.store:
            return error("unknown_name", name=name or "that")
        with stage_events(self._events, Stage.KNOWLEDGE, op="forget", name=name) as end:
            end["removed"] = self.store.forget(name)
        self._forget_state(name)
        return system_turn(DialogueAct.FORGOT, phrase("forgot", names=plural(name)),
                           [ObjectScore(name, 0.0)])

    def _on_merge(self, intent: Intent, utterance: Utterance, view) -> SystemTurn:
        return self._move(intent, "merge")

    def _on_rename(self, intent: Intent, utterance: Utterance, view) -> SystemTurn:
        return self._move(intent, "rename")

    def _move(self, intent: Intent, asked: str) -> SystemTurn:
        """Merge or rename: both carry every sample and relation sample of source along."""
        source = normal_name(intent.slots.get("source"))
        target = normal_name(intent.slots.get("target"))
        if not source or not target:
            return not_understood()
        if source == target:
            return error("same_name", name=source)
        known = self._known()
        if source not in known:
            return error("unknown_name", name=source)
        # Into a known name is a merge whatever the tutor called it; into a new one, a rename.
        op = "merge" if target in known else "rename"
        with stage_events(self._events, Stage.KNOWLEDGE, op=op, source=source, target=target):
            getattr(self.store, op)(source, target)
        self._forget_state(source)
        objects = [ObjectScore(target, 1.0)]
        if asked == "merge" or op == "merge":
            return system_turn(DialogueAct.MERGED, phrase("merged", source=source, target=target),
                               objects)
        return system_turn(DialogueAct.RENAMED,
                           phrase("renamed", old=source, a_name=with_article(target)), objects)

    def _on_knowledge(self, intent: Intent, utterance: Utterance, view) -> SystemTurn:
        objects = self.store.objects()
        if not objects:
            return system_turn(DialogueAct.KNOWLEDGE, phrase("knowledge_empty"))
        described = listing(f"{o.name} ({replies.views(o.samples)})" for o in objects)
        relations = self.store.relations()
        scores = [ObjectScore(o.name, float(o.samples)) for o in objects]
        if not relations:
            return system_turn(DialogueAct.KNOWLEDGE, phrase("knowledge", objects=described),
                               scores)
        rel_text = listing(f"'{r}' ({replies.samples(n)})" for r, n in relations)
        return system_turn(DialogueAct.KNOWLEDGE,
                           phrase("knowledge_relations", objects=described, relations=rel_text),
                           scores)

    def _on_bye(self, intent: Intent, utterance: Utterance, view) -> SystemTurn:
        self.finished = True
        return system_turn(DialogueAct.GOODBYE, phrase("bye"))

    # ------------------------------------------------------------------ confirmation

    def _resolve_pending(self, pending: _Pending, intent: Intent | None,
                         utterance: Utterance, view) -> SystemTurn | None:
        """The answer to "Did you say box?"; None: the tutor moved on, handle normally."""
        check = pending.check
        name = intent.name if intent is not None else None
        if name == "correct":
            return self._learn(check.suggestion, pending.features, pending.view_meta,
                               DialogueAct.LEARNED, "learned")
        if name == "deny":
            if check.kind == "similar":
                # A genuinely different object whose name happens to sound alike.
                turn = self._learn(check.name, pending.features, pending.view_meta,
                                   DialogueAct.LEARNED, "learned")
                return system_turn(turn.act, phrase("kept_new_name", name=check.name,
                                   known=check.suggestion), turn.objects)
        if name in ("deny", "wrong"):
            # Misheard or mistyped: the next name the tutor says, types or spells is for
            # this view.
            region = pending.view_meta.get("region")
            slots = {"which": f"#{region}"} if region is not None else {}
            self._pending = NewName(Intent("learn", slots, 1.0, ""), "object", "",
                                    pending.view, denials=1)
            return system_turn(DialogueAct.ASK_NAME, phrase("ask_name_again"))
        if name in ("relabel", "learn"):
            said = normal_name(intent.slots.get("object"))
            if said and (name == "relabel" or said in (check.name, check.suggestion)):
                # "I said a box" / repeating the name answers the question.
                return self._learn(said, pending.features, pending.view_meta,
                                   DialogueAct.LEARNED, "learned")
        return None

    # ------------------------------------------------------------------ helpers

    def _presented(self, view) -> tuple[tuple[Features, ...], dict] | SystemTurn:
        """Features of the object being presented (a few diverse views when the view is
        part of a longer presentation), or the reason there are none."""
        index = central_index(view)
        if index is None:
            return error("nothing_in_view")
        region, features = view.regions[index], view.features[index]
        floor = min_keypoints()
        if len(features) < floor:
            return error("too_little_detail")
        meta = {"bbox": [int(v) for v in region.bbox],
                "centroid_mm": [float(v) for v in region.centroid_mm],
                "regions": len(view.regions)}
        views = self._presentation if view in self._presentation else []
        if len(views) > 1:
            presented = central_views(views, floor)
            picks = select_view_indices(
                [v.features[i] for v, i in presented],
                ViewSettings(max_views=self.settings.views_per_presentation))
            chosen = [presented[k] for k in picks]
            if chosen:
                meta["presentation"] = {"frames": len(views), "kept": len(chosen)}
                # one appearance per chosen view (_learn gives each sample its own)
                meta["appearances"] = [appearance_meta(v.frame, v.regions[i], v.features[i])
                                       for v, i in chosen]
                return tuple(v.features[i] for v, i in chosen), meta
        return (features,), {**meta, **appearance_meta(view.frame, region, features)}

    def _last_stored(self) -> _Learned | None:
        """The newest sample in the store, as what a session learned (for a new session's
        "that is not what I said"), with its features so it can be relearned."""
        ids = self.store.sample_ids()
        if not ids:
            return None
        (sample,) = [s for s in self.store.samples(since=ids[-1] - 1) if s.id == ids[-1]]
        return _Learned(sample.name, (sample.id,), (sample.features,), dict(sample.view))

    def _see_presented(self, view) -> SeenObject:
        """The one object in view, recognised over the presentation's last frames when it
        has several (the thesis evaluated over 10 frames): it steadies the scores against
        noise, at the price of one match per frame."""
        frames = self._presented_frames(view, self._presentation)
        if len(frames) < 2:
            return self._see(view, back_guess=True)[0]
        region, features = view.regions[0], view.features[0]
        with stage_events(self._events, Stage.PERCEPTION, op="recognize",
                          regions=1, frames=len(frames)) as end:
            recognition = self._recognizer.predict_frames(frames, (view.frame, region, features))
            end["names"] = [recognition.name]
        x, y, z = region.centroid_mm
        return SeenObject(0, region, features, recognition, (float(x), float(y), float(z)),
                          view.frame)

    def _learn(self, name: str, features: Sequence[Features], meta: dict, act: DialogueAct,
               key: str) -> SystemTurn:
        with stage_events(self._events, Stage.KNOWLEDGE, op="learn", name=name) as end:
            # One presentation is one transaction: a crash keeps all of its views or none.
            ids = tuple(self.store.learn_many(name, list(features),
                                              _view_metas(meta, len(features))))
            end["sample"] = ids[-1]
            if len(ids) > 1:
                end["samples"] = list(ids)
        self._learned = _Learned(name, ids, tuple(features), meta)
        self._unlearned = None
        if "centroid_mm" in meta:
            self._scene_names.remember(meta["centroid_mm"], features[-1], name)
        self._recognized = None
        self._described = None
        text = phrase(key, name=name)
        if act is DialogueAct.LEARNED and "presentation" in meta and self._ask_other_side(name):
            # Still a LEARNED turn: "no" after it takes the lesson back, as after any
            # lesson; the question needs no answer, the next "this is a book" is one.
            return system_turn(act, f"{text} {phrase('ask_other_side', name=name)}",
                               [ObjectScore(name, 1.0)], reply="ask_other_side")
        return system_turn(act, text, [ObjectScore(name, 1.0)])

    def _ask_other_side(self, name: str) -> bool:
        """Whether to ask for the side of ``name`` no stored view shows (thesis-style
        initiative, as "Could you show me more of ...?" after recognising): once per name
        a session, within the initiative budget, and only while every stored view of it
        lies within +-60 degrees of the others (perception.views.side_coverage).

        Asked after lessons from a presentation (the camera's frames of the object, as
        live), not after a lesson on one still frame: the thesis's dialogues (Table 1,
        section 3.3, tests/scripts/) are lessons on still pictures and keep their wording
        and their initiative budget.

        It waits for the budget (never right after another unsolicited question) but does
        not spend it: it wants no answer, so it must not hold back the question of Table 1
        ("One of the objects is book, the other is box. Please tell me where ...")."""
        if name in self._sides_settled or not self._may_take_initiative():
            return False
        with stage_events(self._events, Stage.PERCEPTION, op="side_coverage", name=name) as end:
            coverage = side_coverage([s.features for s in self.store.samples(name)])
            end.update(span_degrees=coverage.span_degrees, unrelated=coverage.unrelated)
        self._sides_settled.add(name)
        return coverage.needs_other_side

    def _presented_frames(self, view, presentation: Sequence) -> list[Features]:
        views = list(presentation) if view in presentation else []
        return central_features(views[-self.settings.recognition_frames:], min_keypoints())

    def recognize_presented(self, view, presentation: Sequence = ()) -> list:
        """The Recognition (or None: too little detail) per region that "what is this"
        would answer with, reporting no events: with one object that is part of
        ``presentation``, the mean over its last frames, else each region's own. The live
        page labels with it, so label and spoken answer agree (issue 15)."""
        if len(view_regions(view)) == 1:
            frames = self._presented_frames(view, presentation)
            if len(frames) >= 2:
                return [self._recognizer.predict_frames(
                    frames, (view.frame, view.regions[0], view.features[0]))]
            return [s.recognition for s in self._recognizer.see(view, back_guess=True)]
        return [s.recognition for s in self.recognize(view)]

    def recognize(self, view) -> list[SeenObject]:
        """Every region of ``view`` with its recognition, reporting no events: for labelling
        camera frames, which come several times a second and are not dialogue turns."""
        return self._recognizer.see(view) if view_regions(view) else []

    def _see(self, view, back_guess: bool = False) -> list[SeenObject]:
        with stage_events(self._events, Stage.PERCEPTION, op="recognize",
                          regions=len(view_regions(view))) as end:
            seen = self._recognizer.see(view, back_guess)
            end["names"] = [s.name for s in seen]
        return seen

    def _known(self) -> list[str]:
        return [o.name for o in self.store.objects()]

    def _unsure(self, seen: SeenObject) -> bool:
        counts = {o.name: o.samples for o in self.store.objects()}
        few = counts.get(seen.name, 0) < self.settings.min_samples
        close = (len(seen.recognition.ranked) > 1
                 and seen.recognition.margin < self.settings.small_margin)
        return few or close

    def _may_take_initiative(self) -> bool:
        return self._turns - self._last_initiative >= self.settings.initiative_every

    def _took_initiative(self) -> None:
        self._last_initiative = self._turns

    def _forget_state(self, name: str) -> None:
        self._scene_names.forget_name(name)
        self._sides_settled.discard(name)      # forgotten or renamed: its views are gone
        if self._learned is not None and self._learned.name == name:
            self._learned = None
        if self._recognized is not None and name in (self._recognized.name,
                                                     self._recognized.back_guess):
            self._recognized = None
        if self._described is not None and name in (self._described.target,
                                                    self._described.landmark):
            self._described = None
        self._noticed = None
