"""How the dialogue policy behaves: one frozen, validated settings value."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class DialogueSettings:
    """Knobs of ``DialoguePolicy``.

    initiative_every: at most one unsolicited question (asking for more views, or where
        the shown objects are) every this many turns; tutors bombarded with questions lose
        interest (thesis section 1, Cakmak et al. 2010).
    min_samples: an object with fewer stored views than this is "not known well enough"
        and the agent asks for more views after recognising it.
    small_margin: a recognition whose best score beats the runner-up by less than this
        is unsure (the thesis's correct-next measure seen from the inside).
    confirm_below: a name heard with a word confidence below this is confirmed
        ("Did you say box?") before anything is stored.
    warn_sounds_like: confirm a new name that sounds like a known one ("Did you mean box?").
    views_per_presentation: at most this many diverse views are stored when the tutor
        names an object presented over several frames.
    recognition_frames: a single object is recognised over this many of the latest frames
        of its presentation (the thesis's evaluation mode used 10).
    ask_when_shown: when a new scene with two or more known objects appears, ask where
        they are (Table 1), subject to the same initiative budget.
    confirm_changes_below: a reading that would change what the agent knows (learn,
        forget, merge, rename, relabel; learn since writer A's "its a remote control" was
        stored as "control" at 0.64 without a question) is confirmed first ("Did you mean
        'forget the gnome'?") when the parser's ``Intent.confidence`` is below this. 0.8 was chosen on the NLU
        dev split (tests/data/nlu_dev.tsv: free readings >= 0.8 right 63 of 65) and scored
        on the held-out split (tests/data/nlu_heldout/, four authors: >= 0.8 right 64 of
        65; the one knowledge-changing reading of 43 out-of-domain rows scored 0.51, so it
        is asked about), measured with ``kille-voice bench nlu``. Grammar sentences (1.0)
        and paraphrase-file lines (0.95) are never confirmed.
    confirm_unsure_questions: a decode in the speech engine's middle confidence band
        (``Utterance.unsure``) is confirmed ("Did you say 'this is a book'?") before it is
        acted on; with False (the default) requests that only ask something ("what is
        this", "what do you know", "where is the book") are answered at once, since the
        answer shows what was heard and nothing is stored.
    relation_yes_above, relation_no_below: "is the book to the left of the cup?" is
        answered yes when the relation model gives the relation at least
        ``relation_yes_above``, no below ``relation_no_below``, and "I'm not sure" between.
        Not measured: 0.6 / 0.3 keep a clear gap around the 0.5 decision point of the
        model's logistic regressions, so a placement near a boundary is "not sure".
    relation_contradiction_share: a relation lesson ("the box is to the left of the book")
        whose counterpart the model fitted on the earlier lessons prefers by at least this
        share of the two relations' probability is asked about first ("To me the box looks
        to the right of the book. Is it really to the left of it?"): a misheard left/right
        or a slip would otherwise teach the model the opposite of what it knows
        (``perception.relations.opposite_preferred``). 0.9 is the share catching the most
        swapped lessons while asking about at most 1% of the honest ones on rendered
        placements (``eval relations --synthetic --contradictions``, seed 0: 4 of 473
        honest asked, 315 of 473 swapped caught); scored on the thesis's Table 25 (human
        labels, ``--data``): 1 of 746 honest lessons asked, 587 of 746 swapped caught, and
        on synthetic seed 1: 1 of 469 asked, 317 of 469 caught (20 random orders each).
    relation_side_margin_mm, relation_side_lessons: a relation lesson is also asked about
        when at least ``relation_side_lessons`` earlier lessons of the pair ("left of" and
        "right of") lie ``relation_side_margin_mm`` or more along their axis, all on one side,
        and this one lies that far on the other (``perception.relations.
        side_against_lessons``): one lesson of the pair can tell a swapped word where the
        model of a few lessons is seldom sure. 0 lessons: off. Chosen with the model's
        share as above (``eval relations --contradictions``, ``by_side``): of the margins
        10-80 mm and 1-3 lessons, those asking about at most 1% of the honest lessons both
        on rendered placements seed 0 and on the thesis's Table 25 were 20-80 mm with 3
        lessons; 20 and 30 mm caught the most (seed 0: 383 of 473 swapped caught, 4
        honest asked, against 315 and 4 by the model alone; Table 25: 641 of 746 and 1,
        against 587 and 1), and of equals the larger margin is kept. Scored on four
        simulated tutors written blind (tests/data/relation_placements/).
    """

    initiative_every: int = 3
    min_samples: int = 2
    small_margin: float = 0.05
    confirm_below: float = 0.6
    warn_sounds_like: bool = True
    ask_when_shown: bool = True
    views_per_presentation: int = 4
    recognition_frames: int = 3
    confirm_changes_below: float = 0.8
    confirm_unsure_questions: bool = False
    relation_yes_above: float = 0.6
    relation_no_below: float = 0.3
    relation_contradiction_share: float = 0.9
    relation_side_margin_mm: float = 30.0
    relation_side_lessons: int = 3

    def __post_init__(self) -> None:
        if not isinstance(self.initiative_every, int) or self.initiative_every < 1:
            raise ValueError("initiative_every must be a whole number of turns, at least 1")
        if not isinstance(self.min_samples, int) or self.min_samples < 1:
            raise ValueError("min_samples must be a whole number, at least 1")
        if not isinstance(self.views_per_presentation, int) or self.views_per_presentation < 1:
            raise ValueError("views_per_presentation must be a whole number, at least 1")
        if not isinstance(self.recognition_frames, int) or self.recognition_frames < 1:
            raise ValueError("recognition_frames must be a whole number, at least 1")
        if not 0.0 <= self.small_margin <= 1.0:
            raise ValueError("small_margin must lie between 0 and 1")
        if not 0.0 <= self.confirm_below <= 1.0:
            raise ValueError("confirm_below must lie between 0 and 1")
        if not 0.0 <= self.confirm_changes_below <= 1.0:
            raise ValueError("confirm_changes_below must lie between 0 and 1")
        if not 0.0 <= self.relation_no_below <= self.relation_yes_above <= 1.0:
            raise ValueError("relation_no_below and relation_yes_above must lie between 0 "
                             "and 1, the first not above the second")
        if not self.relation_side_margin_mm > 0.0:
            raise ValueError("relation_side_margin_mm must be above 0")
        if not isinstance(self.relation_side_lessons, int) or self.relation_side_lessons < 0:
            raise ValueError("relation_side_lessons must be a whole number, 0 (off) or more")
        if not 0.5 < self.relation_contradiction_share <= 1.0:
            raise ValueError("relation_contradiction_share must lie above 0.5 and at most 1 "
                             "(1: never ask)")
