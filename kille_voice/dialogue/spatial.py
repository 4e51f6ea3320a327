"""Spatial relation requests of the dialogue (thesis section 4.2, issue 5).

"The bottle is to the left of the book" teaches a relation sample (target - landmark, in
mm, from the two recognised regions' centres); "where are these?", "where is the book?" and
"what is this?" with several objects in view describe the scene with the relation model.
A mixin of ``DialoguePolicy``: it uses the policy's store, recogniser, relation model and
events, and keeps ``_described`` (what "correct" after a description reinforces).
"""

from __future__ import annotations

from dataclasses import dataclass

from kille_voice.dialogue.acts import error, normal_name, not_understood, system_turn
from kille_voice.dialogue.reference import left_to_right, position_word
from kille_voice.dialogue.replies import listing, phrase, with_article
from kille_voice.dialogue.scene import SeenObject
from kille_voice.events import stage_events
from kille_voice.messages import DialogueAct, Intent, ObjectScore, Stage, SystemTurn, Utterance


@dataclass(frozen=True)
class Described:
    """The last relation the agent described: "correct" stores it as a sample."""

    target: str
    relation: str
    landmark: str
    vector: tuple[float, float, float]


def _relation_slots(intent: Intent) -> tuple[str, str, str] | None:
    """(target, relation, landmark) of a relation sentence, spelt as stored; None when one
    is missing."""
    target, relation, landmark = (normal_name(intent.slots.get(k))
                                  for k in ("target", "relation", "landmark"))
    return (target, relation, landmark) if target and landmark and relation else None


class SpatialRequests:
    """Learning and describing relations between the objects in view."""

    def _on_relation(self, intent: Intent, utterance: Utterance, view) -> SystemTurn:
        slots = _relation_slots(intent)
        if slots is None:
            return not_understood()
        target, relation, landmark = slots
        seen = self._see(view)
        problem = self._pair_problem(seen)
        if problem is not None:
            return problem
        names = [s.name for s in seen]
        for wanted in (target, landmark):
            if wanted not in names:
                return error("not_in_view", a_name=with_article(wanted),
                             names=listing(with_article(n) for n in names))
            if names.count(wanted) > 1:
                return error("ambiguous_pair", name=with_article(wanted))
        if target == landmark:
            return error("ambiguous_pair", name=with_article(target))
        t = seen[names.index(target)]
        lm = seen[names.index(landmark)]
        vector = tuple(a - b for a, b in zip(t.centre, lm.centre))
        scores = [ObjectScore(target, t.score), ObjectScore(landmark, lm.score)]

        def store() -> SystemTurn:
            self._add_relation(relation, target, landmark, vector)
            self._described = None
            return system_turn(DialogueAct.RELATION_LEARNED,
                               phrase("relation_learned", relation=relation), scores, relation)

        share = self.settings.relation_contradiction_share
        opposite = self._relations.opposite(relation, vector, share) if share < 1.0 else None
        if opposite is None and self.settings.relation_side_lessons:
            opposite = self._relations.other_side(relation, vector,
                                                  self.settings.relation_side_margin_mm,
                                                  self.settings.relation_side_lessons)
        if opposite is not None:
            # Against the tutor's own earlier lessons: a misheard "left" for "right" or a
            # slip. Asked once; yes stores it as said, no stores nothing (rule 1).
            return self._ask(store, "change_declined", phrase(
                "relation_contradicted", target=target, opposite=opposite,
                landmark=landmark, relation=relation), no_act=DialogueAct.ERROR)
        return store()

    def _on_where_these(self, intent: Intent, utterance: Utterance, view) -> SystemTurn:
        seen = self._see(view)
        problem = self._pair_problem(seen)
        if problem is not None:
            return problem
        return self._describe(seen, focus=None)

    def _on_where_is(self, intent: Intent, utterance: Utterance, view) -> SystemTurn:
        focus = normal_name(intent.slots.get("object"))
        seen = self._see(view)
        if not seen:
            return error("nothing_in_view")
        names = [s.name for s in seen if s.name]
        if focus not in names:
            shown = listing(with_article(n) for n in names) or "nothing I know"
            return error("not_in_view", a_name=with_article(focus), names=shown)
        problem = self._pair_problem(seen)
        if problem is not None:
            return problem
        return self._describe(seen, focus=focus)

    def _on_check_relation(self, intent: Intent, utterance: Utterance, view) -> SystemTurn:
        """"Is the book to the left of the cup?": yes, no or "I'm not sure", with the
        relation model's probability of that relation for the two objects in view."""
        slots = _relation_slots(intent)
        if slots is None:
            return not_understood()
        target, relation, landmark = slots
        seen = self._see(view)
        if not seen:
            return error("nothing_in_view")
        names = [s.name for s in seen]
        for wanted in (target, landmark):
            if wanted not in names:
                shown = listing(with_article(n) for n in names if n) or "nothing I know"
                return error("not_in_view", a_name=with_article(wanted), names=shown)
            if names.count(wanted) > 1 or target == landmark:
                return error("ambiguous_pair", name=with_article(wanted))
        if not self._relations.known:
            return system_turn(DialogueAct.ASK_RELATION, phrase("no_relations_yet"))
        t, lm = seen[names.index(target)], seen[names.index(landmark)]
        p = self._relations.probability(relation, tuple(a - b for a, b in zip(t.centre,
                                                                             lm.centre)))
        if p is None:
            return error("unknown_relation", relation=relation)
        if p >= self.settings.relation_yes_above:
            key = "relation_yes"
        elif p < self.settings.relation_no_below:
            key = "relation_no"
        else:
            key = "relation_unsure"
        return system_turn(DialogueAct.RELATION_DESCRIBED,
                           phrase(key, target=target, relation=relation, landmark=landmark,
                                  percent=round(100 * p)),
                           [ObjectScore(target, t.score), ObjectScore(landmark, lm.score)],
                           relation)

    def _on_help(self, intent: Intent, utterance: Utterance, view) -> SystemTurn:
        """A few sentences that fit what is in view and what the agent knows."""
        seen = self._see(view) if view is not None and view.regions else []
        known = [o.name for o in self.store.objects()]
        if not seen:
            if not known:
                return system_turn(DialogueAct.KNOWLEDGE, phrase("help_empty"))
            examples = ["what do you know", f"forget the {known[0]}"]
            return system_turn(DialogueAct.KNOWLEDGE, phrase(
                "help_examples", examples=listing(f"'{e}'" for e in examples)))
        names = [s.name for s in seen if s.name]
        unknown = len(names) < len(seen)
        examples = ["what is this"]
        if len(seen) == 1:
            examples.append(f"this is {with_article(seen[0].name or 'cup')}")
        else:
            examples.append(f"the left one is {with_article('cup')}" if unknown
                            else f"where is the {names[0]}")
        if len(names) >= 2:
            relation = next((r for r, _ in self.store.relations()), "to the left of")
            examples.append(f"the {names[0]} is {relation} the {names[1]}")
            if self._relations.known:
                examples.append(f"is the {names[1]} {relation} the {names[0]}")
        examples.append("what do you know")
        return system_turn(DialogueAct.KNOWLEDGE, phrase(
            "help_examples", examples=listing(f"'{e}'" for e in examples)))

    def _recognize_scene(self, seen: list[SeenObject], regions) -> SystemTurn:
        """'What is this?' with several objects: what each one is, left to right, and with
        relations known, where they are (Appendix A).

        An answer, not a question (issue 12 B): the thesis asked "Please tell me where these
        things are" here, which left "what is this" unanswered; the question now waits for
        the agent's next turn of its own (``notice``).
        """
        order = left_to_right(regions)
        by_index = {s.index: s for s in seen}
        # A back guess names an object not seen elsewhere in view, and only one region.
        guesses = [s.back_guess for s in seen if not s.name and s.back_guess]
        named = {s.name for s in seen if s.name}
        parts = []
        for rank, i in enumerate(order):
            s = by_index[i]
            side = position_word(rank, len(order))
            guess = None if s.name else s.back_guess
            if s.name:
                parts.append(phrase("scene_known", side=side, a_name=with_article(s.name)))
            elif guess and guess not in named and guesses.count(guess) == 1:
                parts.append(phrase("scene_back_guess", side=side, name=guess))
            elif s.recognition is not None and s.recognition.looks_like:
                parts.append(phrase("scene_looks_like", side=side,
                                    a_kind=with_article(s.recognition.looks_like)))
            else:
                parts.append(phrase("scene_unknown", side=side))
        text = listing(parts)
        text = text[:1].upper() + text[1:] + "."
        self._recognized = None
        scores = [ObjectScore(s.name, s.score) for s in (by_index[i] for i in order) if s.name]
        names = [s.name for s in seen]
        if all(names) and len(set(names)) == len(names) and self._relations.known:
            described = self._describe(seen, focus=None)
            return system_turn(described.act, f"{text} {described.text}", described.objects,
                               described.relation)
        if not scores:
            return system_turn(DialogueAct.UNKNOWN, text)
        return system_turn(DialogueAct.RECOGNIZED, text, scores)

    def _pair_problem(self, seen: list[SeenObject]) -> SystemTurn | None:
        """Why these regions cannot be related (too few, some unknown), or None."""
        if not seen:
            return error("nothing_in_view")
        if len(seen) < 2:
            return error("only_one_object")
        known = [s.name for s in seen if s.name]
        if len(known) == len(seen):
            return None
        scores = [ObjectScore(s.name, s.score) for s in seen if s.name]
        if not known:
            return system_turn(DialogueAct.UNKNOWN, phrase("all_unknown_pair"))
        return system_turn(DialogueAct.ASK_NAME,
                           phrase("unknown_in_pair", known=listing(known)), scores)

    def _ask_relation(self, seen: list[SeenObject]) -> SystemTurn:
        names = [s.name for s in seen]
        if len(names) == 2:
            text = phrase("seen_two", first=names[0], second=names[1])
        else:
            text = phrase("seen_many", names=listing(with_article(n) for n in names))
        return system_turn(DialogueAct.ASK_RELATION, text,
                           [ObjectScore(s.name, s.score) for s in seen])

    def _describe(self, seen: list[SeenObject], focus: str | None) -> SystemTurn:
        if not self._relations.known:
            return system_turn(DialogueAct.ASK_RELATION, phrase("no_relations_yet"),
                               [ObjectScore(s.name, s.score) for s in seen])
        centroids = [(s.name, s.centre) for s in seen]
        target, relation, landmark = self._relations.describe(centroids, focus=focus)
        by_name = {s.name: s for s in seen}
        t, lm = by_name[target], by_name[landmark]
        self._described = Described(target, relation, landmark,
                                     tuple(a - b for a, b in zip(t.centre, lm.centre)))
        self._recognized = None
        return system_turn(DialogueAct.RELATION_DESCRIBED,
                           phrase("relation_described", target=target, relation=relation,
                           landmark=landmark),
                           [ObjectScore(target, t.score), ObjectScore(landmark, lm.score)],
                           relation)

    def _add_relation(self, relation: str, target: str, landmark: str, vector) -> None:
        with stage_events(self._events, Stage.KNOWLEDGE, op="add_relation_sample",
                          relation=relation, target=target, landmark=landmark) as end:
            end["sample"] = self.store.add_relation_sample(
                relation, target, landmark, tuple(float(v) for v in vector))
