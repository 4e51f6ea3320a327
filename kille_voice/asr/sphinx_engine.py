"""PocketSphinx 5 with the grammar's JSGF: the embedded default recogniser.

A JSGF search forces every sound onto some path of the grammar, so the result is only
accepted when it passes four gates, each cheap:

1. energy: under 0.15 s of frames above -40 dBFS is silence ("I didn't hear anything");
2. voicing: under 0.1 s of pitched frames is noise, a cough, clicks or hum (engine.py);
3. completeness: PocketSphinx returns the best *partial* path when no sentence fits
   ("where is the"), so the text must be a whole sentence (``Grammar.match``); when it is
   not, the lattice's 10 best paths are searched for a whole sentence first (on the first
   decode only: the unpadded retry below takes its best path or nothing);
4. confidence (confidence.py): the grammar path's score per frame minus the score per frame
   of PocketSphinx's all-phone loop on the same audio. Speech of the grammar fits its path
   nearly as well as the unconstrained loop; another sentence forced onto the grammar, or
   music, fits far worse; the voice and the channel move both scores and mostly cancel.
   Three bands: high is accepted, middle is accepted with ``Utterance.unsure`` (the
   dialogue asks "Did you say ...?"), low is refused; a refused sentence stays in
   ``last_candidate`` with its ``last_scores``. The thresholds were fitted on the voice
   families of audio_fixtures/ and audio_fixtures/voices/ and checked with each family
   held out (``kille-voice bench asr`` reports both).
   The gate before it thresholded the absolute score per frame against a centre fitted on
   the espeak-ng fixtures (``normalised_gate=False`` still does, and so does a model
   adapted to the tutor, with the centre in its adaptation.json): that score depends on
   the voice as much as on the sentence, so voices the model scores low were refused even
   when decoded right.

Tried on the fixtures and dropped (``kille-voice bench asr`` before and after): other
feature settings (no noise removal, live CMN, other filter-bank edges, dither), frequency
warping ensembles (3 warps voting: +3 of 88 for 3 times the time; the best of 5 warps
would only reach 73), British-English espeak variants (they fix "apple" and break "box"
and "cup", net -4), re-decoding the object word's span against the object names alone
(much worse without its context), N-best voting on intent and slots (+1), wider beams.
What did work is speaker adaptation of the acoustic model itself (adapt.py).
The phone loop on a second decoder in a thread, beside the grammar decode
(``parallel_phone_loop``, in): the binding releases the GIL in process_raw and the scores
are identical (tests/test_asr_sphinx.py). Timed on ``transcribe`` it gained nothing: on this
shared 2-core machine (load 1.1-5.8) the process never got a second core (39 voices clips
took 523 instead of 496 ms at 10 taught names, 1307 instead of 1275 at 100). Where it
counts, the reply through the devices (``bench live``, 8 turns a cell, two runs each way
alternated, load 0.45-0.75), in turn → beside: voice activity p50 600/650 → 570/590 ms at 10
objects and 820/810 → 700/760 at 100; push-to-talk 180/190 → 180/280 at 10 and 320/390 →
440/420 at 100 (its decode starts while the key is still down, and both cores are busy when
the key goes up). Two more runs, loop beside for voice activity and in turn for
push-to-talk: VAD 600/650 and 790/790, push-to-talk 180/210 and 330/340: voice activity's
gain is some 20-40 ms, within the runs' spread. In for voice activity; ``run`` opens the
engine with it off for push-to-talk (``AgentSettings.engine_options``).
Narrower word beams, to decode faster (issue 18; ``bench asr`` with the bands as shipped and
refitted per held-out family): wbeam 1e-24..1e-18 cut the CPU of a decode by 20-45% at
100 taught names, but the whistle of voices/nonspeech then came out of the unpadded retry
as "the middle one" above every band, and bands refitted to refuse it kept 6-42 of the
held-out families' right sentences instead of 96/47/57. A narrow first pass with the retry
at the default beam (1e-26) kept 96/47/57 and no non-speech, for 15% less CPU, but let 3 of
12 festival off-grammar sentences through (2 before). Not in: the default beam.
The compiled grammar with its equivalent states merged (PocketSphinx copies <object> into
each of its 16 references: a bisimulation, refined until stable, that merged only states
whose incoming words end in the same phones, so every word keeps its triphone contexts; the
graph was rebuilt with FsgModel and ``add_fsg``): 2,350 → 482 states at 100 taught names,
every best path and its score the same on 40 fixture clips, ``transcribe`` 14-17% less CPU
(load 2.7). Merging without the phone condition (215 states) changed 5 of 20 scores and 2
texts. Not in: the lattice lost its duplicate paths, so the word posteriors rose (a name's
0.747 became 0.8, 0.2 became 0.294), and the dialogue's ``confirm_below`` was chosen on the
posteriors as they are; one refused clip's N-best also changed. Some 40 ms at 100 names
would not have brought issue 18's latency to its goals, and the confirmations that keep
wrong names out of the store would have had to be fitted again.
Where the time goes at 100 taught names (in-01b, CPU, load 2.3): the grammar pass's
process_raw 111-118 ms, its ``hyp()`` 75-79 ms (the lattice, its best path and the word
posteriors: ``bestpath=True``), the phone loop 72 ms. Without the lattice
(``lattice=False``, an option, not the default): the Viterbi path's score against bands of
its own (VITERBI_*), each word's confidence from its own frames against the phone loop's
(confidence.word_fit, through a logistic fitted on right and wrong names), a best path with
under 0.15 s of words refused (the Viterbi path put "bye" on a beep and a fan, where the
lattice gave no path), and the lattice built only when the N best are searched
(PocketSphinx builds it from the decode's history on demand; no decode of the 564 clips of
``bench asr`` took an N-best alternative). ``kille-voice bench asr --json`` (load 5-8),
bands refitted with each family held out, lattice on -> off: right sentences espeak-ng 96
-> 93 of 152 (plain decoder 94), flite 47 -> 48 of 63 (47), festival 57 -> 58 of 64 (57);
of them asked first 12/17/25 -> 5/6/9; wrong acted on without a question 18/1/1 -> 15/2/0;
off-grammar 2/24, 1/12, 2/12 -> 2/24, 2/12, 1/12; non-speech 0 of 15 both. New names (222
clips, bands fitted on all families): 0 -> 9 decoded sure as a known name's "this is a ..."
(the name check asked about all 9 with the word confidence as shipped, fitted on all
families). The word fit separates right from wrong names where the lattice's posterior does
not (median right/wrong name: espeak-ng -12.7/-27.7 per frame, flite 0.6/-23.2, festival
-3.4/-27.6; posteriors 1.0/0.8, 1.0/0.71, 1.0/0.57, and 88 of 147 wrong names at or over
``confirm_below``), but fitted with one family held out it asked about 28 of 30 right
espeak-ng names and let 3 of 63 wrong flite names through unasked (the lattice's posterior:
5 of 29 and 36 of 56; ``name_check_by_family``). CPU per ``transcribe`` (both threads; 8
clean clips of voices/ as ``bench vocabulary --clips 4`` picks them and names, each decoded
3 times, median; load 8.5-10.7, so all inflated), lattice on -> off: 284 -> 197 ms at 0
taught names, 336 -> 229 at 10, 394 -> 317 at 100. ``bench live --turns 8``, one run each
(off at load 0.5-3.0, then on at 3.0-2.9), p50/p95 ms, on -> off: voice activity 640/680 ->
540/573 at 10 objects and 750/840 -> 660/732 at 100; push-to-talk 230/260 -> 170/226 and
410/781 -> 250/439. Not in: espeak-ng below the plain decoder and below today's 96, flite's
wrong decodes acted on and its off-grammar sentences accepted up (2 of 12: over 1 in 10),
and 9 new names sure. The path's acoustic score alone (its segments' ascr without the
grammar's and the fillers' language scores), against the phone loop, on the same decodes
and folds: espeak-ng 95, flite 49, festival 58 right, wrong acted on 16/2/0, off-grammar
2/24, 1/12, 2/12, non-speech 0: still under 96 and over flite's 1, and picked by its
held-out figures among 4 weights of the language score.
Finishing from a live pass instead of decoding the take again (issue 18 part 4; not in). The
work left after the end of speech at 100 taught names is mostly the lattice, not the search:
on sentences with a name in them (the first 8 clean ``known`` clips of voices/, "call it an
apple" and the like; CPU medians, load 1.7-7) the grammar pass searched for 143-178 ms and
its ``hyp()`` took 246-267 more, 218-230 of them building the lattice (``get_lattice`` on a
lattice-free decoder); on in-01b, which has no name, 120-137 and 68-69; the phone loop
72-87. Fed in 0.1 s blocks while the audio arrives, what is left after the speech (the
take's closing silence and the padding, ``end_utt``, ``hyp()``) is 218-266 ms of the grammar
pass's 337-464 and 20-26 of the loop's 72-87: some 40% less CPU, and what remains is the
lattice, which PocketSphinx builds only at the end. The blocks change what is heard, though:
the model's feat.params asks for batch CMN, which PocketSphinx applies only to a whole
utterance (``process_raw(full_utt=True)``); in blocks it is live CMN from a prior
(``set_cmn``, read back with ``get_cmn``; ``cmninit`` 40,3,-1 by default) that it updates as
it goes, so even the utterance's own batch mean as the prior does not give the batch scores.
Measured with the prior taken as the batch mean of the pass's own first 0.6 s (the padding
and the take's first 0.3 s: no history, so the same clip is heard the same way in any
session), both passes in blocks, ``bench asr --json`` (load 5-9), bands refitted with each
family held out, batch -> blocks: right espeak-ng 96 -> 92, festival 57 -> 52, flite 47 ->
42; wrong acted on unasked 18/1/1 -> 10/0/1; off-grammar 2/24, 2/12, 1/12 -> 4/24, 0/12,
1/12; non-speech 0 both; 203 -> 185 of 279 right with the shipped bands. Through the
endpointer (``bench endpoint --json``, load 2-8), the take heard as its whole file: fixtures
89 -> 79 of 100, voices/known 171 -> 155 of 191; grammar sentences right from the take 56 ->
47 and 132 -> 120; off-grammar takes accepted 2 -> 5 of 36 (a take's first 0.3 s is not its
file's, so neither is its prior). The phone loop alone in blocks (the grammar pass batch):
right 102/57/47, but espeak-ng's off-grammar 2 -> 3 of 24 (over 1 in 10), asked first
12/34/21 -> 27/51/47, and one wrong festival name stored without a question (0 before;
``name_check_by_family``). The model's own prior (40,3,-1) is the live CMN dropped above; a
prior carried over from the session's earlier takes makes a clip's decode depend on what
came before it, the fault ``_fresh_utterance`` removes. So the take is decoded once more as
a whole, and the remaining saving would be in the lattice's construction (PocketSphinx's C
code), which no setting of PocketSphinx 5 bounds (its configuration has no maxedge-like
option).
Tried and dropped: the grammar search's limits (issue 18). The FSG search reads beam,
pbeam, wbeam and maxhmmpf (fsg_search.c; maxwpf is the n-gram search's only): over maxhmmpf
active HMMs a frame, it narrows that frame's beams by 10%, down to a tenth. At 100 taught
names 130-310 HMMs a frame are active on average (24,592 in the lextree), so the default
30,000 never binds. CPU a decode, ms at 0 / 100 names (``bench vocabulary --names 0,100
--repeats 3 --clips 3``, run with the option set; load 4-9): set A (``--skip 0``) default
260-334 / 327-361, maxhmmpf 500 283 / 352, 300 275-313 / 335-349, 200 229-258 / 304-313,
150 267-286 / 299-308, 100 206-234 / 294-359, 50 162 / 263, 20 168 / 265; set B
(``--skip 3``) default 354-395 / 678-768, 300 314 / 498, 200 281 / 400, 150 259 / 433, 100
249 / 437, 75 280 / 466, 50 248-254 / 295-306. At 200 and under B's "call this the cup"
came out "call this the benelux" at 100 names, and at 75 one off-grammar clip, at 50 two,
came out as sentences. 300, chosen so, scored on set C (``--skip 6``): 289/262 -> 240/241
at 0 and 429/486 -> 344/328 at 100 names (-26%), the same texts; but held out (``bench asr
--json``, bands refitted with each family held out, load 7-9) espeak-ng 96 -> 91 of 152
right and wrong acted on unasked 18 -> 20 (flite 47 -> 48 and 1, festival 57 and 1 both),
off-grammar 2/24, 2/12, 1/12 -> 2/24, 1/12, 1/12, non-speech 0 both; with the shipped bands
off-grammar accepted 4 -> 6 of 48; at 100 taught names, over the 140 clean known,
off-grammar and non-speech clips of voices/, 82 right both and wrong 17 -> 19. The grammar
search alone (its process_raw and ``hyp()``, set A, min of 5, load 6): default 202 ms, beam
1e-40 202, 1e-32 228, pbeam 1e-36 235, 1e-28 207 (the phone loop kept at its own beams);
fsgusefiller off 117, but two of the three "call it an apple" were lost and all three
off-grammar clips came out as sentences ("that is correct"). ds 2 (the acoustic scores of
every other frame, both passes): 293 -> 214 ms on set A, but held out right 96/57/47 ->
30/41/28 (espeak-ng/festival/flite; load 4-5), and with the shipped bands a non-speech clip
and 7 of 48 off-grammar sentences through. None is in.

New names (issue 12) are not detected here; besides the four ways in the README, measured
on audio_fixtures/voices/ (new_names and known sets, nothing fitted but a grid searched):
- the sentence's carrier with the name slot open to a phone loop (single-phone dictionary
  words), decoded with at most 3,000 active HMMs a frame: 1.4-5 s a clip instead of 40 s,
  but the loop's prior weight only acts within the beam: at 1e-3..1e-10 every name, known
  or not, went to the loop, at 1e-30 the loop was pruned away and none did;
- the phones the all-phone loop (the gate's own decode) put in the name's span, against the
  pronunciations of the known names (edit distance over length), only where the gate was not
  sure and the carrier's own phones fitted: of the thresholds searched, those that flagged
  at most 1 of 84 right known-name sentences as new found at most 20 of 162 new names
  (flite, festival, espeak-ng); 34 of 162 cost 4 of 84. Dropped: too few found, and a
  tutor would be asked to type known names.
- seven features of the grammar decode (the name word's lattice posterior, the share of the
  30 best paths with the same name, name-minus-carrier fit in the grammar decode and in the
  phone loop, the phone edit distance above, the name span's duration against its expected
  one, the sentence's normalised score) in a logistic regression fitted on two voice families
  and scored on the third (held-out AUC 0.85-0.97): at most 2 of 110 right known-name
  sentences flagged, 58 of 222 new names found, and 17 of 48 off-grammar sentences would be
  asked "Is it called ...?"; its cut moved from 0.85 to 3.16 between folds. Only 183 of the
  222 decode to a sentence with a name slot at all, so no detector on this decode passes 82%.
  Spelling the name from the 20,000 commonest dictionary words (by en-us.lm.bin's unigrams)
  with the carrier fixed got 1 of 12 clips right, at 1.5-160 s of CPU a clip.

File audio is padded with a little quiet at both ends because PocketSphinx drops the last
word when the audio stops inside it; a take that then yields no sentence is decoded once
more without the padding, which a few takes need (its best path only: with its N-best
alternative too, a whistle got through as a sentence, and refusing it cost right decodes of
other voices; see _decode). Audio that starts inside its first word
(a recording cut at the first sound) is also decoded as it is, and when that gives the
padded sentence minus leading words it wins: there the padding had added a word ("ten of
clubs" came out "five ten of clubs" on PocketSphinx's own test recording).
"""

from __future__ import annotations

import warnings

import itertools
import math
import threading
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from kille_voice.asr.adapt import read_adaptation
from kille_voice.asr.confidence import (HIGH, LOW, MIDDLE, STORING_INTENTS, band,
                                        normalised_score, word_confidence, word_fit)
from kille_voice.asr.engine import (LOW_CONFIDENCE, NOT_IN_GRAMMAR, NOTHING_RECOGNISED,
                                    EngineBase)
from kille_voice.audio.wavio import TARGET_RATE
from kille_voice.errors import GrammarError, ModelError
from kille_voice.language.pronunciation import ARPABET, espeak_pronunciations, letter_to_sound
from kille_voice.messages import Utterance, Word

GRAMMAR_SEARCH = "kille_grammar"
FREE_SEARCH = "kille_free"
PHONE_SEARCH = "kille_phones"     # the all-phone loop: the reference of the normalised gate
_FRAMES_PER_SECOND = 100
_LN_BASE = math.log(1.0001)       # PocketSphinx scores are logs in base 1.0001
# A first word starting this few frames after the padding starts with the audio itself.
_AUDIO_START_FRAMES = 3
BASE_CONFIDENCE_CENTRE = -31.5
# The normalised gate's bands (grammar path minus phone loop, per frame, in the units of
# ``last_scores``), fitted by confidence.calibrate_bands on the 279 grammar sentences, 48
# off-grammar sentences and 15 non-speech clips of audio_fixtures/ and audio_fixtures/voices/
# (espeak-ng, flite and festival voices): the most right sentences with at most 1 in 10
# off-grammar and no non-speech through; over sure_above at most 1 in 20 accepted decodes
# was wrong. Until the unpadded retry stopped taking N-best alternatives the refusal sat at
# -15.0, pinned there by one whistle decoded as "the middle one" (-15.02): 195 of 279 right
# then, 203 now. Fitted with one family held out, refuse_below lies between -16.44 and
# -15.91 and each held-out family keeps at least as many right sentences as the plain
# decoder (``bench asr``, ``gate_by_family``).
NORMALISED_REFUSE_BELOW = -16.36
NORMALISED_SURE_ABOVE = -7.2
# A sentence that stores a name (confidence.STORING_INTENTS) is sure only over this: on the
# same data at most 1 in 50 accepted decodes over it was wrong (calibrate_bands with
# max_sure_error_rate 0.02). Fitted on the known-name sentences only; the new-name clips
# of audio_fixtures/voices/new_names/ were scored with it, not used to fit it.
NORMALISED_SURE_ABOVE_STORING = -3.7
# Without the lattice (``SphinxSettings.lattice`` off, an option; see the module's notes):
# the same three bands for the Viterbi path's score, fitted by calibrate_bands on the same
# 279 + 48 + 15 clips with the lattice off (the two limits as above; storing: 1 in 50).
VITERBI_REFUSE_BELOW = -15.53
VITERBI_SURE_ABOVE = -8.80
VITERBI_SURE_ABOVE_STORING = -8.38
# Its word confidence: logistic((word_fit - centre) / scale), a logistic regression of
# right against wrong names on the name words' fit (confidence.fit_word_logistic) over the
# 209 "this is a NAME" decodes of all three families, known names and new_names alike (43
# right); fitted with one family held out the centre moved between -12.3 and -5.1.
WORD_SCORE_CENTRE = -8.32
WORD_SCORE_SCALE = 8.14
# Without the lattice, a best path whose words cover less than the energy gate's 0.15 s of
# speech (wavio.is_silent) is no sentence: the Viterbi path put "bye" on 6 and 10 frames of
# a beep and a fan (through every band), where the lattice gave no path at all.
_MIN_WORD_FRAMES = 15
_MODEL_FILES = ("mdef", "means", "variances", "feat.params", "transition_matrices")


@dataclass(frozen=True)
class SphinxSettings:
    pad_seconds: float = 0.3       # quiet added before and after the audio
    pad_dbfs: float = -66.0        # its level: a faint floor, never digital zero
    topn: int = 8                  # Gaussians per senone; 8 beat the default 4 on the fixtures
    # weight of the grammar's word-transition scores against the acoustics; the model's
    # 6.5 is tuned for a statistical language model, 5 kept 3 more fixture sentences right
    language_weight: float = 5.0
    score_gate: bool = True        # gate 4; off = accept every complete sentence
    # confidence = logistic((grammar path score per frame - centre) / scale); None: the
    # centre calibrated for the model in use (BASE_CONFIDENCE_CENTRE, or an adapted model's)
    confidence_centre: float | None = None
    confidence_scale: float = 2.0
    min_confidence: float = 0.5    # calibrated on audio_fixtures (bench asr reports it)
    espeak_variants: bool = True   # add espeak-ng pronunciations of grammar words as variants
    voicing_gate: bool = True      # reject sound without voiced frames before decoding
    nbest: int = 10                # alternatives searched when the best path is no sentence
    retry_unpadded: bool = True    # decode again without padding when no sentence came out
    # a model directory from `kille-voice models adapt`; None: the bundled US-English model
    acoustic_model: str | None = None
    word_beam: float | None = None  # None: PocketSphinx's default, or an adapted model's own
    # The normalised gate (confidence.py): the grammar path against the all-phone loop on
    # the same audio, per frame. Off: the absolute score against ``confidence_centre``.
    normalised_gate: bool = True
    refuse_below: float = NORMALISED_REFUSE_BELOW   # under it: refused (calibrated, see there)
    sure_above: float = NORMALISED_SURE_ABOVE       # under it (and not refused): unsure
    sure_above_storing: float = NORMALISED_SURE_ABOVE_STORING   # the same, for learn & co.
    # A model adapted to the tutor keeps the absolute gate, which has no band for sentences
    # that store a name: such a sentence it accepts is asked about first ("Did you say
    # 'this is a kettle'?"). Measured 2026-12-17 with ``bench spelling --adapted`` (each
    # voice of the spelled lessons enrolled on grammars/enrollment.txt): without it the
    # adapted models heard new names' learn clips surely as known names, and 16 of the 16
    # tuning names' 48 lessons (17 of the 48 blind names') had a wrong name in the store
    # before the tutor's no, where the bundled model's storing band had none.
    adapted_storing_asked: bool = True
    normalised_scale: float = 2.0                   # of the 0..1 confidence shown for it
    # The phone loop on its own decoder in a thread, beside the grammar pass: the same
    # scores, less wall time when a second core is free (issue 18; see the module's notes).
    # ``run`` turns it off for push-to-talk, whose reply it made later.
    parallel_phone_loop: bool = True
    # PocketSphinx's lattice after each grammar decode (its ``bestpath``): the sentence's
    # score rescored over it and each word's posterior (``Word.confidence``). Off: the
    # Viterbi path's score, the lattice built only when the best path is no whole sentence
    # (for its N best), and each word's confidence acoustic, from its frames against the
    # phone loop's on the same frames (``word_score_centre``/``word_score_scale``); the
    # gate then uses the viterbi_* bands below (issue 18's latency; the module's notes).
    lattice: bool = True
    word_score_centre: float = WORD_SCORE_CENTRE
    word_score_scale: float = WORD_SCORE_SCALE
    # refuse_below, sure_above and sure_above_storing of the Viterbi path's score, in
    # place of the three above when ``lattice`` is off (fitted apart: see VITERBI_*)
    viterbi_refuse_below: float = VITERBI_REFUSE_BELOW
    viterbi_sure_above: float = VITERBI_SURE_ABOVE
    viterbi_sure_above_storing: float = VITERBI_SURE_ABOVE_STORING

    def __post_init__(self) -> None:
        if not 0.0 <= self.pad_seconds <= 2.0:
            raise ValueError("pad_seconds must be between 0 and 2")
        if self.topn < 1:
            raise ValueError("topn must be at least 1")
        if not 0.0 < self.language_weight <= 30.0:
            raise ValueError("language_weight must be above 0 and at most 30")
        if not 0 <= self.nbest <= 100:
            raise ValueError("nbest must be between 0 and 100")
        if self.confidence_scale <= 0:
            raise ValueError("confidence_scale must be positive")
        if not 0.0 <= self.min_confidence <= 1.0:
            raise ValueError("min_confidence must be between 0 and 1")
        if self.word_beam is not None and not 0.0 < self.word_beam < 1.0:
            raise ValueError("word_beam must be between 0 and 1")
        if self.sure_above < self.refuse_below or self.sure_above_storing < self.refuse_below:
            raise ValueError("sure_above and sure_above_storing must not be below refuse_below")
        if self.normalised_scale <= 0:
            raise ValueError("normalised_scale must be positive")
        if self.word_score_scale <= 0:
            raise ValueError("word_score_scale must be positive")
        if min(self.viterbi_sure_above, self.viterbi_sure_above_storing) < \
                self.viterbi_refuse_below:
            raise ValueError("viterbi_sure_above and viterbi_sure_above_storing must not be "
                             "below viterbi_refuse_below")

    def bands(self) -> tuple[float, float, float]:
        """(refuse_below, sure_above, sure_above_storing) of the score in use."""
        if self.lattice:
            return self.refuse_below, self.sure_above, self.sure_above_storing
        return (self.viterbi_refuse_below, self.viterbi_sure_above,
                self.viterbi_sure_above_storing)


class SphinxEngine(EngineBase):
    """Grammar-constrained (or free-vocabulary) PocketSphinx recogniser."""

    name = "sphinx"

    def __init__(self, grammar=None, settings: SphinxSettings = SphinxSettings()):
        super().__init__(grammar=None)
        self.settings = settings
        self.voicing_gate = settings.voicing_gate
        try:
            import pocketsphinx  # lazy: heavy (the decoder's C library)
        except ImportError:
            raise ModelError("pocketsphinx is not installed; pip install pocketsphinx.") from None
        self._ps = pocketsphinx
        self.adaptation, model, self.confidence_centre = _model_options(settings)
        self._decoder_options = dict(samprate=TARGET_RATE, loglevel="FATAL", topn=settings.topn,
                                     lw=settings.language_weight, bestpath=settings.lattice,
                                     lm=None,
                                     **model)
        try:
            self._decoder = pocketsphinx.Decoder(**self._decoder_options)
        except (RuntimeError, ValueError) as exc:
            where = settings.acoustic_model or "its US-English model"
            raise ModelError(f"PocketSphinx could not load {where} ({exc}); "
                             + ("adapt again with `kille-voice models adapt`."
                                if settings.acoustic_model else "reinstall pocketsphinx.")
                             ) from None
        self._has_free = False
        try:
            self._decoder.add_allphone_file(PHONE_SEARCH, None)
        except RuntimeError as exc:
            raise ModelError(f"PocketSphinx cannot build its phone loop ({exc}).") from None
        self._variants_added: set[str] = set()
        # The phone loop's own decoder, run on a second core while the grammar pass runs;
        # the lock keeps it to one decode at a time. Made now for a grammar (0.15 s), so the
        # tutor's first sentence does not wait for it; else at the first decode needing it.
        self._loop_decoder = None
        self._loop_lock = threading.Lock()
        self._early_loop: _EarlyLoop | None = None
        self.set_grammar(grammar)
        if grammar is not None:
            self._ensure_loop_decoder()
        rng = np.random.default_rng(0)
        self._pad = (rng.standard_normal(int(settings.pad_seconds * TARGET_RATE))
                     * 32768 * 10 ** (settings.pad_dbfs / 20)).astype(np.int16)

    def describe_engine(self) -> str:
        if self.settings.acoustic_model is None:
            return "PocketSphinx (US-English model bundled with pocketsphinx)"
        a = self.adaptation or {}
        who = f" to {a['speaker']}" if a.get("speaker") else ""
        return (f"PocketSphinx (US-English model adapted{who} from {a.get('takes', '?')} "
                f"sentences, {self.settings.acoustic_model})")

    # --- grammar -------------------------------------------------------------------------

    def set_grammar(self, grammar) -> list[str]:
        if grammar is None:
            self.grammar = None
            self.unusable_words = []
            self._ensure_free_search()
            self._decoder.activate_search(FREE_SEARCH)
            return []
        unusable = self._add_pronunciations(sorted(grammar.vocabulary()))
        try:
            self._decoder.add_jsgf_string(GRAMMAR_SEARCH, grammar.to_jsgf())
        except (ValueError, RuntimeError) as exc:
            raise GrammarError(f"PocketSphinx cannot use this grammar ({exc})",
                               getattr(grammar, "path", None)) from None
        self._decoder.activate_search(GRAMMAR_SEARCH)
        self.grammar = grammar
        self.unusable_words = unusable
        return unusable

    def _add_pronunciations(self, words: list[str]) -> list[str]:
        """Give every grammar word a pronunciation; return the words that got none."""
        unusable = []
        additions: list[tuple[str, str]] = []
        known = {w: self._decoder.lookup_word(w) for w in words}
        # Missing words need a pronunciation; known ones get espeak-ng's as a variant.
        wanted = [w for w in words if known[w] is None or (
            self.settings.espeak_variants and w not in self._variants_added)]
        spoken = espeak_pronunciations(wanted)
        for word in words:
            if known[word] is None:
                # The decoder's dictionary is cmudict, so a word it lacks is not in
                # cmudict either: generate it (espeak-ng, else letter rules).
                phones = spoken.get(word) or " ".join(
                    p for p in letter_to_sound(word) if p in ARPABET)
                if phones:
                    additions.append((word, phones))
                else:
                    unusable.append(word)
            elif self.settings.espeak_variants and word not in self._variants_added:
                # A further pronunciation, as espeak-ng says the word: it helps voices the
                # dictionary's entries miss (and the synthetic fixtures).
                self._variants_added.add(word)
                variant = spoken.get(word, "")
                slot = self._free_variant_slot(word, variant)
                if variant and slot is not None:
                    additions.append((slot, variant))
        for i, (word, phones) in enumerate(additions):
            # one rebuild of the search's dictionary, on the last word
            self._decoder.add_word(word, phones, update=i == len(additions) - 1)
        return unusable

    def _free_variant_slot(self, word: str, phones: str) -> str | None:
        """The next free ``word(N)`` name, or None when ``phones`` is already an entry."""
        for n in range(1, 10):
            name = word if n == 1 else f"{word}({n})"
            known = self._decoder.lookup_word(name)
            if known is None:
                return name
            if known == phones:
                return None
        return None

    # --- decoding ------------------------------------------------------------------------

    def close(self) -> None:
        early, self._early_loop = self._early_loop, None
        if early is not None:
            early.thread.join()

    def _fresh_utterance(self, decoder=None) -> None:
        """Start an utterance that owes nothing to the ones before it.

        The model's feat.params turns on PocketSphinx's noise removal, whose noise estimate
        carries over from one utterance into the next, and the model's settings win over the
        decoder's, so ``remove_noise=False`` is ignored. The same clip therefore decoded
        differently by what came before it: "this is an cup" first in a session and "this
        is a book" after two other takes, and through the microphone it changed from play
        to play (issue 18). ``start_stream`` resets that estimate; its deprecation note says
        it is unnecessary, which these decodes disprove, so the warning is silenced. With
        it, every decode equals a fresh decoder's on the same audio.
        """
        decoder = decoder or self._decoder
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", DeprecationWarning)
            decoder.start_stream()
        decoder.start_utt()

    def _run(self, search: str, pcm: np.ndarray, full_utt: bool = True, decoder=None):
        decoder = decoder or self._decoder
        decoder.activate_search(search)
        self._fresh_utterance(decoder)
        decoder.process_raw(pcm.tobytes(), full_utt=full_utt)
        decoder.end_utt()
        return decoder.hyp()

    def _uses_phone_loop(self) -> bool:
        s = self.settings
        return s.score_gate and s.normalised_gate and self.adaptation is None

    def _ensure_loop_decoder(self) -> bool:
        """Whether the phone loop runs beside the grammar pass; its decoder made if so."""
        if not (self.settings.parallel_phone_loop and self._uses_phone_loop()):
            return False
        if self._loop_decoder is None:
            try:
                decoder = self._ps.Decoder(**self._decoder_options)
                decoder.add_allphone_file(PHONE_SEARCH, None)
            except RuntimeError as exc:
                raise ModelError(f"PocketSphinx cannot build its phone loop ({exc}).") from None
            self._loop_decoder = decoder
        return True

    def _start_phone_loop(self, audio: np.ndarray) -> None:
        """Start the phone loop on ``audio`` beside the grammar pass (issue 18's latency).

        The binding releases the GIL in process_raw, so with a core free the loop costs no
        wall time; its decoder is separate, so its result is the one the grammar decoder
        would give (the same options, a fresh utterance each time).
        """
        if not self._ensure_loop_decoder():
            return
        early = _EarlyLoop(audio)

        def run() -> None:
            try:
                with self._loop_lock:
                    early.hyp = self._run(PHONE_SEARCH, audio, decoder=self._loop_decoder)
                    early.segments = self._loop_segments(self._loop_decoder)
            except RuntimeError as exc:         # read again in turn by _phone_loop
                early.error = exc

        early.thread = threading.Thread(target=run, name="kille-phone-loop", daemon=True)
        early.thread.start()
        self._early_loop = early

    def _phone_loop(self, audio: np.ndarray):
        """The phone loop's best hypothesis on ``audio`` and its segments (see
        ``_loop_segments``): the one started beside the grammar pass when it was started on
        this very array, else decoded now."""
        early = self._early_loop
        if early is not None and early.audio is audio:
            early.thread.join()
            self._early_loop = None
            if early.error is None:
                return early.hyp, early.segments
        decoder = self._loop_decoder or self._decoder
        with self._loop_lock:
            hyp = self._run(PHONE_SEARCH, audio, decoder=decoder)
            return hyp, self._loop_segments(decoder)

    def _loop_segments(self, decoder) -> tuple[tuple[int, int, float], ...]:
        """(first frame, last frame, acoustic log score) of each phone of the loop's last
        decode; only the lattice-free word confidence needs them (empty otherwise)."""
        if self.settings.lattice:
            return ()
        return tuple((s.start_frame, s.end_frame, _log_score(s.ascore))
                     for s in decoder.seg() or ())

    def _decode(self, pcm: np.ndarray) -> Utterance:
        padded = np.concatenate([self._pad, pcm, self._pad])
        seconds = len(pcm) / TARGET_RATE
        if self.grammar is None:
            hyp = self._run(FREE_SEARCH, padded)
            return self._result(hyp, seconds, confidence=hyp.prob if hyp else 0.0)
        self._start_phone_loop(padded)
        hyp = self._run(GRAMMAR_SEARCH, padded)
        if self._speech_at_start():
            # Audio that starts inside a word (a recording cut at the first sound): there
            # the padding can add a word the tutor did not say ("ten of clubs" came out
            # as "five ten of clubs"). The audio as it is decides when its sentence is
            # the padded one without those leading words.
            padded_words = hyp.hypstr.split() if hyp is not None else []
            bare = self._run(GRAMMAR_SEARCH, pcm)
            bare_words = bare.hypstr.split() if bare is not None else []
            if (bare_words and len(bare_words) < len(padded_words)
                    and padded_words[-len(bare_words):] == bare_words
                    and self.match(bare.hypstr) is not None):
                return self._judge(bare, pcm, seconds)
            hyp = self._run(GRAMMAR_SEARCH, padded)
        result = self._judge(hyp, padded, seconds)
        if (self.settings.retry_unpadded and len(self._pad)
                and self.last_rejection in (NOTHING_RECOGNISED, NOT_IN_GRAMMAR)):
            # The padding that saves the last word of most takes costs a few others
            # their path to the sentence's end; those get a second pass without it.
            # The retry takes its best path only, never an N-best alternative: a second
            # decode whose best path is not a sentence is a third guess. Through that
            # double fallback a whistle (voices/nonspeech/451) came out as "the middle
            # one" at -15.02, and as no non-speech may pass, that one clip set the
            # refusal threshold of every held-out-family fold, refusing right decodes of
            # espeak-ng and festival voices that the plain decoder gets (bench asr).
            first, kept = self.last_rejection, (self.last_candidate, self.last_scores)
            retry = self._judge(self._run(GRAMMAR_SEARCH, pcm), pcm, seconds,
                                alternatives=False)
            if retry.text:
                return retry
            self.last_rejection = first
            if not self.last_candidate:
                self.last_candidate, self.last_scores = kept
        return result

    def _speech_at_start(self) -> bool:
        """Whether the last (padded) decode put its first word where the audio begins."""
        pad = len(self._pad) / TARGET_RATE * _FRAMES_PER_SECOND
        if pad <= 0:
            return False
        for seg in self._decoder.seg() or ():
            if seg.word.startswith(("<", "[")) or seg.word == "(NULL)":
                continue
            return seg.start_frame <= pad + _AUDIO_START_FRAMES
        return False

    def _judge(self, hyp, padded: np.ndarray, seconds: float,
               alternatives: bool = True) -> Utterance:
        """The Utterance for the decode ``hyp`` of ``padded``; with ``alternatives``, a best
        path that is no whole sentence gives way to the first N-best path that is one."""
        text = hyp.hypstr.strip() if hyp is not None else ""
        spans = self._word_spans()
        words = tuple(Word(w, p) for w, p, _, _, _ in spans)
        self.last_scores = {}
        self.last_candidate = ""
        if not text or (not self.settings.lattice and spans
                        and sum(last - first + 1 for *_, first, last, _ in spans)
                        < _MIN_WORD_FRAMES):
            self.last_rejection = NOTHING_RECOGNISED
            return Utterance("", engine=self.name, confidence=0.0, seconds=seconds)
        if self.match(text) is None:
            # The best path ended inside a sentence; the lattice's next best paths often
            # hold the whole sentence (the gate below still judges it).
            hyp = self._complete_alternative() if alternatives else None
            if hyp is None:
                self.last_rejection = NOT_IN_GRAMMAR
                return Utterance("", words=words, engine=self.name, confidence=0.0,
                                 seconds=seconds)
            text = hyp.hypstr.strip()
            words = tuple(Word(w, 0.5) for w in text.split())   # no segmentation for it
            spans = ()
        frames = max(1.0, len(padded) / TARGET_RATE * _FRAMES_PER_SECOND)
        per_frame = _log_score(hyp.best_score) / frames
        self.last_candidate = text
        self.last_scores = {"per_frame": round(per_frame, 3)}
        if self.settings.lattice:           # without it, Hypothesis.prob is always 1
            self.last_scores["posterior"] = round(float(hyp.prob), 4)
        confidence, which, loop_segments = self._confidence(text, per_frame, padded, frames)
        if not self.settings.lattice and spans:
            words = self._acoustic_words(spans, loop_segments)
        if which == LOW:
            self.last_rejection = LOW_CONFIDENCE
            return Utterance("", words=words, engine=self.name, confidence=confidence,
                             seconds=seconds)
        self.last_rejection = None
        return Utterance(text, words=words, engine=self.name, confidence=confidence,
                         in_grammar=True, seconds=seconds, unsure=which == MIDDLE)

    def _ensure_free_search(self) -> None:
        if not self._has_free:
            self._decoder.add_lm_file(FREE_SEARCH, self._ps.get_model_path("en-us/en-us.lm.bin"))
            self._has_free = True

    def _confidence(self, text: str, per_frame: float, audio: np.ndarray, frames: float
                    ) -> tuple[float, str, tuple]:
        """The 0..1 confidence and band of the sentence ``text`` whose grammar path scored
        ``per_frame`` on ``audio`` (confidence.py), and the phone loop's segments when it
        ran (``_loop_segments``); the scores go to ``last_scores``."""
        s = self.settings
        if not s.score_gate:
            return 1.0, HIGH, self._phone_loop(audio)[1] if not s.lattice else ()
        if not s.normalised_gate or self.adaptation is not None:
            # A model adapted to the tutor keeps the absolute gate with the centre its
            # adaptation was measured with (adapt.py); the bands were fitted on the
            # bundled model only.
            confidence = 1.0 / (1.0 + math.exp(-(per_frame - self.confidence_centre)
                                               / s.confidence_scale))
            which = HIGH if confidence >= s.min_confidence else LOW
            if which == HIGH and self.adaptation is not None and s.adapted_storing_asked:
                intent = self.match(text)
                if intent is not None and intent.name in STORING_INTENTS:
                    which = MIDDLE      # asked about first ("Did you say ...?"): see there
            return confidence, which, self._phone_loop(audio)[1] if not s.lattice else ()
        loop, segments = self._phone_loop(audio)
        loop_per_frame = _log_score(loop.best_score) / frames if loop is not None else 0.0
        score = normalised_score(per_frame, loop_per_frame)
        intent = self.match(text)
        storing = intent is not None and intent.name in STORING_INTENTS
        refuse_below, sure_above, sure_above_storing = s.bands()
        which = band(score, refuse_below, sure_above_storing if storing else sure_above)
        self.last_scores.update(phone_loop_per_frame=round(loop_per_frame, 3),
                                normalised=round(score, 3), band=which)
        confidence = 1.0 / (1.0 + math.exp(-(score - refuse_below) / s.normalised_scale))
        return confidence, which, segments

    def _acoustic_words(self, spans, loop_segments) -> tuple[Word, ...]:
        """The words of ``spans`` (``_word_spans``), each with the confidence of its own
        frames: its acoustic score against the phone loop's on the same frames, per frame
        (confidence.word_fit), through the logistic of ``word_score_centre``/``_scale``
        (confidence.word_confidence); [word, fit per frame, frames] go to
        ``last_scores["word_fit"]``."""
        s = self.settings
        out, fits = [], []
        for word, _, first, last, acoustic in spans:
            fit = word_fit(acoustic, first, last, loop_segments)
            fits.append([word, None if fit is None else round(fit, 3), last - first + 1])
            out.append(Word(word, word_confidence(fit, s.word_score_centre,
                                                  s.word_score_scale)))
        self.last_scores["word_fit"] = fits
        return tuple(out)

    def _complete_alternative(self):
        """The first of the N best hypotheses that is a whole grammar sentence, or None."""
        nbest = self._decoder.nbest()
        for hyp in itertools.islice(nbest or (), self.settings.nbest):
            if hyp is not None and self.match(hyp.hypstr) is not None:
                return hyp
        return None

    def _word_spans(self) -> tuple[tuple[str, float, int, int, float], ...]:
        """(word, posterior, first frame, last frame, acoustic log score) of each word of
        the last decode's best path, fillers left out; the posterior is the lattice's (with
        ``lattice`` off, PocketSphinx gives the path's exp'd score there instead)."""
        out = []
        for seg in self._decoder.seg() or ():
            word = seg.word
            if word.startswith("<") or word.startswith("[") or word in ("(NULL)",):
                continue
            out.append((word.split("(")[0], float(min(1.0, max(0.0, seg.prob))),
                        seg.start_frame, seg.end_frame, _log_score(seg.ascore)))
        return tuple(out)

    def _words(self) -> tuple[Word, ...]:
        return tuple(Word(w, p) for w, p, _, _, _ in self._word_spans())

    def _result(self, hyp, seconds: float, confidence: float) -> Utterance:
        text = hyp.hypstr.strip() if hyp is not None else ""
        self.last_rejection = None if text else NOTHING_RECOGNISED
        intent = self.match(text)
        return Utterance(text, words=self._words(), engine=self.name,
                         confidence=float(confidence) if text else 0.0,
                         in_grammar=intent is not None, seconds=seconds)

    # --- streaming -----------------------------------------------------------------------

    def _stream_start(self) -> None:
        self._decoder.activate_search(GRAMMAR_SEARCH if self.grammar is not None
                                      else FREE_SEARCH)
        self._fresh_utterance()
        self._decoder.process_raw(self._pad.tobytes())

    def _stream_feed(self, pcm: np.ndarray) -> str:
        self._decoder.process_raw(pcm.tobytes())
        hyp = self._decoder.hyp()
        return hyp.hypstr if hyp is not None else ""

    def _stream_finish(self, pcm: np.ndarray) -> Utterance:
        self._decoder.process_raw(self._pad.tobytes())
        self._decoder.end_utt()
        # The live pass gave the partial results; the final answer comes from one pass over
        # the whole utterance (batch normalisation), the same as ``transcribe``: finished
        # from the live pass, it heard less right held out (the module's notes, issue 18).
        return self.transcribe(pcm)


@dataclass
class _EarlyLoop:
    """A phone-loop decode started beside the grammar pass, on ``audio``."""

    audio: np.ndarray
    thread: threading.Thread | None = None
    hyp: object = None
    segments: tuple = ()
    error: Exception | None = None


def _model_options(settings: SphinxSettings) -> tuple[dict | None, dict, float]:
    """An adapted model's ``adaptation.json`` (None for the bundled model), the decoder
    options for it (its directory, the word beam it was tuned with) and the gate's centre.
    A value set in ``settings`` wins over the model's own."""
    options: dict = {}
    record = None
    if settings.acoustic_model is not None:
        options["hmm"] = _checked_model_dir(settings.acoustic_model)
        record = read_adaptation(settings.acoustic_model)
    own = record or {}
    beam = settings.word_beam or _number(own.get("word_beam"))
    if beam is not None and 0.0 < beam < 1.0:
        options["wbeam"] = beam
    centre = settings.confidence_centre
    if centre is None:
        centre = _number(own.get("confidence_centre"))
    return record, options, BASE_CONFIDENCE_CENTRE if centre is None else centre


def _number(value) -> float | None:
    return float(value) if isinstance(value, (int, float)) and not isinstance(value, bool) else None


def _checked_model_dir(path: str) -> str:
    p = Path(path)
    if not p.is_dir():
        raise ModelError(f"The acoustic model {p} does not exist; make one with "
                         "`kille-voice models adapt` or fix the path.")
    missing = [name for name in _MODEL_FILES if not (p / name).is_file()]
    if not ((p / "sendump").is_file() or (p / "mixture_weights").is_file()):
        missing.append("sendump")
    if missing:
        raise ModelError(f"{p} is not a PocketSphinx acoustic model: {', '.join(missing)} "
                         "missing; adapt again with `kille-voice models adapt`.")
    return str(p)


def _log_score(value: float) -> float:
    """Back from PocketSphinx's exp'd score to its log (base 1.0001) value."""
    return math.log(value) / _LN_BASE if value > 0 else -1e12
