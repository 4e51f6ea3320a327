"""``kille-voice bench spelling``: teaching a new name by spelling it, as whole lessons.

Data: audio_fixtures/voices/spelled/ (make_spelled.py: 16 names not in objects.txt, each
spelled once in each of three synthesizer families, flite, festival and espeak-ng, half of
them noisy) and, for "this is a kettle" and for the answers a tutor gives while a name is
asked for, audio_fixtures/voices/new_names/ and known/ of the same families, and the
answers among make_fixtures.py's espeak-ng clips (audio_fixtures/in-*: "yes", "no", ...).

Three parts, each fitted on two families and scored on the third (cross-validated by
family; nothing of the held-out family is used to fit what scores it):

1. choice: which decode a turn is while a name is asked for. Every spelled clip and every
   known-name answer sentence (yes, no, "I meant a box", "this is a cup", ...) is decoded
   with the engine's grammar and with the spelling decoder (whose score weighed is the
   letter trie's when it found a word, else the loop's); ``spelling_wins``'s margin is
   fitted as the one that takes the most spelled clips as spelled while no training answer
   the grammar accepted is taken as spelled (midpoint of the gap).
2. name: the letter costs of ``spelled_names`` (substitution, insertion and deletion, LM
   prior), chosen on a grid by the most right names on the two families; each clip's
   candidates are the 20 nearest words under the default costs for its letter string (for
   each N-best string when the decoder gives several; by default it gives one), re-ranked
   under each grid point (so the grid does not search the dictionary again).
3. lessons: per spelled clip, through the whole agent with the held-out fold's margin and
   costs: a rendered object in view, the learn clip ("this is a kettle", same family), the
   agent's answer, then a simulated tutor who plays the spelled clip whenever a name is
   asked for and answers "yes" (typed) only when the proposed name is the one meant,
   "no" otherwise (also to "Ok, I learned cap.", which is then unlearned). The lesson
   ends when the right name is stored, when only typing is asked for, or after
   ``MAX_TURNS`` tutor turns. Reported per family: right / wrong stored / not stored,
   wrong names that were ever in the store, and tutor turns.

Measured (2026-12-16, load 6-8 on the shared 2 cores, 445 s): held out by family, right
5/16 flite, 3/16 festival, 0/16 espeak-ng (8/48), 0 wrong names stored and none ever in
the store; the agent asked for the name in 33 lessons (the other 15 ended with the learn
clip refused twice as "didn't catch that"), right in 8 of those. Since two refused spoken
turns in a row offer spelling (dialogue.policy ``_offer_spelling``; load 4.9-5.2, 714 s,
other tests running alongside): right 5/16 flite, 3/16 festival, 1/16 espeak-ng (9/48),
0 wrong stored, none ever in the store; the name is asked for in all 48 lessons (mean
tutor turns 5.6 / 6.6 / 6.1). The rescued lessons mostly end at "Please type the name"
because their spelling is read wrong or, under the margin, as a grammar sentence (flite
"orange" as "what is this": answered, nothing stored). The letters are the weak part: 2 of 48 clips decode to exactly their letters
(flite "lamp", festival "lamp"); the name lookup recovers a few more ("sdjplar" ->
stapler, "umbrpllf" -> umbrella, "helapphomas" -> headphones), and the second spelling
proposes the next nearest word ("hfmmar": hammar, then hammer). espeak-ng's letters are
not recognised at all (its pauses fill with letters, its k and t vanish). Typing stays the
way that always works; a spelling costs the tutor a turn or two at most and never a
wrong name.

With the letter trie (asr.spelling TRIE_VOCABULARY: 20k words of the LM, weighted 0.5,
its word before the loop's letters; 2026-12-16, load 1.0-1.9, 881 s): right 8/16 flite,
8/16 festival, 5/16 espeak-ng (21/48, 44%), 0 wrong stored, none ever in the store, the
name asked for in all 48 lessons (mean tutor turns 4.9 / 5.5 / 5.3); the first proposal is
the name in 8 / 11 / 7 clips (letters exact). Of the 27 lessons not stored, 5 had the word
right ("lamp", "toaster", "screwdriver" of festival; "screwdriver", "orange" of espeak-ng)
but the turn was taken as a grammar sentence or refused under the held-out margin, which
weighs the free loop's score, not the trie's. CPU per spelling decode (trie, loop and phone
loop): mean 2.66 s, max 4.91 s, against 0.26 s (max 0.49) for the loop alone (load 0.9);
the trie is built on the first decode, 0.93 s of CPU.

With the choice weighing the trie's normalised score when it found a word
(``SpelledLetters.choice_normalised``; 2026-12-16, load 1.0-1.2, 858 s): right 8/16 flite,
10/16 festival, 6/16 espeak-ng (24/48, 50%), 0 wrong stored, none ever in the store; held-out
margins -0.36 / -0.36 / -7.688 (the loop's: -2.874 / -5.323 / -10.645); spellings taken 14 /
14 / 14 of 16 (14 / 12 / 12); accepted answers taken as spelled 0/25, 0/29, 10/63 (0, 0,
15/63); mean tutor turns 4.9 / 5.0 / 5.2. Festival's "toaster" and "screwdriver" and
espeak-ng's "orange" are now taken. CPU per spelling decode: mean 2.94 s, max 5.57 s (the
same three decodes; load 1.0-1.2 against 0.9).

Where the 24 misses come from (2026-12-16; each lesson row has ``miss``, each fold
``misses``; counted first from one decode of every clip, simulating the lessons with the
bench's own fits, which gives its 8 / 10 / 6 and margins exactly): stapler outside the
trie's vocabulary 3 (all families); the trie heard no word 2 (flite candle, espeak-ng
spoon, both babble); the trie heard the name but the turn was taken as the grammar's
sentence 2 (festival lamp as "it is the gnome", espeak-ng screwdriver as "when i said a
shoebox ..."; espeak-ng's held-out margin, -7.688, is set by flite and festival answers);
the trie heard another word 17: flite 6 (spoon, wallet, umbrella, screwdriver, orange, pear
as insomnia, flower, flynn, spinning, feet, nazi; flite's 8 misses are its 8 noisy clips,
its 8 clean ones are right), festival 4
(kettle, pencil, hammer as apple, eviction, annoy in babble; pear as "par" clean), espeak-ng
7 (kettle, lamp, toaster, hammer, laptop, jar as quebec, arab, bother, hummer, lived, der:
its two clean voices, en_gb_x_rp and en_029_m2, 2 of 8 right; pear as nails in babble). 13
of those 17 words start with a wrong letter (w heard as f, p as e or n, j as d, k as a or
q). Every lesson right was right at the first "Is it called ...?": no second spelling has
found the name. The carrier is not the cause: every noisy clip has one, but flite's 8
noisy clips rendered clean with the same carrier and voice give 6 of 8 (stapler outside
the vocabulary; pear as "pair"), and noisy without the carrier 1 of 8. What was tried on
the decode and dropped: asr.spelling's comment under TRIE_DECODER_OPTIONS. Second
proposals: the trie lattice's next words are other wrong words, and the nearest spelling
of the denied word is mostly its plural ("apples", "evictions"); proposing instead the
nearest word to the loop's letters alone reaches only festival's stapler ("sdjplar"),
whose turn the choice already gives to the grammar ("that is a paint can"), so 0 more
lessons: not adopted. The goal (36 of 48) needs the letters themselves heard right in
noise and in espeak-ng's clean voices.

The bench run with that breakdown (2026-12-16, load 3-8 with other benches and tests on the
2 cores, 1375 s, 14.3 min of CPU): right 8/16 flite, 10/16 festival, 6/16 espeak-ng (24/48),
each right after one confirmation; 0 wrong stored, none ever in the store; misses: outside
the vocabulary 1/1/1, no trie word 1/0/1, another trie word 6/4/7, the choice 0/1/1, later
0/0/0; margins -0.36 / -0.36 / -7.688; accepted answers taken as spelled 0/25, 0/29, 10/63.
CPU per spelling decode: mean 2.99 s, max 5.74 s; the trie's build 0.94 s.

The trie's words of things (2026-12-17; asr.spelling TRIE_VOCABULARY_KIND "things": the
10,039 words of the LM that WordNet files as artifacts, food, plants, animals or natural
objects, chosen on the trie's words for the 16 names' clips, 30 of 48 against 26), load 2-4
with another bench beside it: right 8/16 flite, 11/16 festival, 9/16 espeak-ng (28/48), each
after one confirmation, 0 wrong stored, none ever in the store; misses: no trie word 2/0/0,
another trie word 6/4/6, the choice 0/1/1, none outside the vocabulary; margins as before;
CPU per decode mean 2.78 s, max 5.34 (1229 s). ``--set heldout``: 48 names written blind
(make_spelled.py --set heldout), each fold fitted on the other families' clips of the 16:
with the last release's 20,000 words 6/10/2 right (18/48; 16 after one confirmation),
mean 4.97 s a decode, and 2 espeak-ng lessons had a wrong name in the store before the
tutor's no ("rake" heard as "this is a shoebox", "dinosaur" as "this is a bottle": spelled
letters the grammar took sure as a learn sentence); with the words of things 9/13/3
(25/48), the same 2 stored. Since a changing sentence heard while a name is asked for is
asked about (Agent._spelled_or_said): 9/13/3 (25/48), 0 wrong stored, none ever in the
store, mean 2.76 s a decode (1486 s); misses outside the vocabulary 1/1/1 (colander ...),
no trie word 1/0/1, another trie word 5/2/6, the choice 0/0/4, later 0/0/1.

After the tutor has enrolled (``--adapted``, 2026-12-17): each of the 11 voices of the
clips reads grammars/enrollment.txt's 30 sentences, rendered at bench time with
make_voice_families' synthesize() and mix() (its programs, voice, level; the rate rotating
over that voice's stretches), clean, and is adapted on them as ``kille-voice models adapt``
does (SpeakerAdapter: MAP, with brown-noise copies); its clips (spelled, answers) are
decoded and its lessons run with that model. Tuned on what: the enrollment sentences ->
the voice's spelled clips (none of which are enrollment sentences); the margin and letter
costs, as without the flag, on two families' (adapted) decodes -> the third. espeak-ng's
en-029+m2 cannot be enrolled: SpeakerAdapter refuses its reading (10 of 30 takes not heard
as their own sentence by the bundled model, as `models adapt` would refuse that tutor), so
its 4 lessons and make_fixtures.py's 52 answers (voices no fixture table renders) go
through the bundled model: 64 of 195 decodes bundled, 131 adapted. Adapting took 8-14 s a
voice (116 s for 10). The 16 names' learn clips are of another voice of the family in 31 of
48 lessons; a lesson decodes them with its spelled clip's voice's model (one tutor).
The 16 names (load 0.2-5.3 with other helpers' jobs, 1238 s wall, 1069 s CPU, 3.2 GB
peak): right 11/16 flite, 12/16 festival, 5/16 espeak-ng (28/48, as without adaptation:
8/11/9), each after one confirmation, 0 wrong stored at the end, but a wrong name was in
the store in 16 of 48 lessons (4/8/4; 0 without adaptation): the adapted model hears the
learn clip "this is a kettle" sure as a known name ("Ok, I learned apple.") and stores it
before the tutor's no, in 6 of the 17 lessons whose learn clip is the tutor's own voice
and 10 of the 31 of another voice, so the new-name detection calibrated on the bundled
model does not hold after adaptation. The trie's word is the name in 12/13/9 clips (34 of
48, against 30 bundled); misses: no trie word 1/1/0, another trie word 3/2/7, the choice
1/1/4 (espeak-ng's held-out margin, -0.36, set by flite's and festival's adapted answers),
later 0; accepted answers taken as spelled 0/24, 0/28, 0/65; margins -4.77 / -4.77 / -0.36.
espeak-ng per voice: en-gb-x-rp 2/4, en-us+f4 1/4, gbclan+klatt 1/4, en-029+m2 (bundled)
1/4. CPU per spelled decode mean 3.37 s, max 6.08 (3.22 s without the 10 tries' first
builds, 7.0 s in all). The simulated tutor now also spells after "Ok, sorry. I forgot
about it. What is it called?" (a no to a stored wrong name); before that the first run
stopped there, 17/48. Without the flag the bench never stores a wrong name, so that turn
never comes and its lessons are unchanged.
``--adapted --set heldout`` (the 48 blind names, learn clips all of the spelled clip's
voice; folds fitted on the other families' adapted decodes of the 16; load 0.2-1.6, 1510 s
wall, 1506 s CPU, models reused from the run above): right 9/16 flite, 10/16 festival,
5/16 espeak-ng (24/48, 23 after one confirmation; 25/48 without adaptation: 9/13/3), 0
wrong stored at the end, a wrong name in the store in 17 of 48 lessons (7/5/5; 0
without adaptation); misses: outside the vocabulary 1/1/1, no trie word 0/0/1, another
trie word 5/2/7, the choice 1/3/2, later 0; the trie's word the name in 10/12/7; accepted
answers taken as spelled 0/24, 0/28, 0/65. CPU per spelled decode mean 4.72 s, max 7.54
(4.51 s without the 10 first trie builds; 2.76 s without adaptation). Adaptation is not
adopted for spelling: it does not raise the right lessons toward 36 of 48 (28 -> 28,
25 -> 24), it slows a spelled decode, and it breaks "no wrong name in the store" through
the learn sentence, which needs the storing band re-fitted for adapted models first.
Since an adapted model's sentences that store a name are asked about first
(asr.sphinx_engine SphinxSettings.adapted_storing_asked, 2026-12-17; load 0.6-2.5 with a CI
run beside it, 820 s wall, models reused): the 16 names right 11/12/5 (28/48, each after one
confirmation), a wrong name in the store in 0 of 48 lessons (16 before), misses as above;
CPU per spelled decode mean 3.04 s, max 5.34.
"""

from __future__ import annotations

import importlib.util
import itertools
import json
import math
import re
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path
from typing import Callable

from kille_voice.agent import Agent
from kille_voice.asr.adapt import (SpeakerAdapter, load_prompts, prompt_listing,
                                   read_adaptation, read_enrollment, take_file_name)
from kille_voice.asr.sphinx_engine import SphinxEngine, SphinxSettings
from kille_voice.asr.spelling import SPELLING_MARGIN, SpellingDecoder, spelling_wins
from kille_voice.audio.wavio import read_wav, write_wav
from kille_voice.bench.common import ratio
from kille_voice.config import PROJECT_DIR
from kille_voice.errors import AudioError, DataFileError, ModelError
from kille_voice.knowledge.store import KnowledgeStore
from kille_voice.language.grammar import Grammar
from kille_voice.language.names import plain_name
from kille_voice.language.spelled_names import (LetterCosts, letter_distance, lm_floor,
                                                nearest_words,
                                                unigram_log_probs)
from kille_voice.messages import DialogueAct
from kille_voice.sources.synthetic import SceneObject, render_scene

FAMILIES = ("flite", "festival", "espeak")
# Answers a tutor may give while a name is asked for: these must stay sentences.
ANSWER_INTENTS = ("correct", "deny", "wrong", "relabel", "learn", "merge", "rename")
MAX_TURNS = 8
SHORTLIST = 20
GRID = {"substitute": (0.5, 1.0, 1.5, 2.0), "insert": (0.5, 0.8, 1.2),
        "delete": (0.5, 0.8, 1.2), "prior": (0.0, 0.05, 0.1, 0.2)}


def voices_dir() -> Path:
    return PROJECT_DIR / "audio_fixtures" / "voices"


def _manifest(path: Path) -> list[dict]:
    try:
        return json.loads(path.read_text())
    except FileNotFoundError:
        raise DataFileError(f"{path} does not exist; run audio_fixtures/make_spelled.py.") \
            from None


# --- 1. decoding both ways --------------------------------------------------------------

def decode_both(engine: SphinxEngine, speller: SpellingDecoder, wav: Path) -> dict:
    pcm = read_wav(wav)
    utterance = engine.transcribe(pcm)
    scores = dict(engine.last_scores)
    cpu = time.process_time()
    spelled = speller.decode(pcm)
    cpu = time.process_time() - cpu
    return {"spelling_cpu_seconds": cpu, "text": utterance.text,
            "grammar_normalised": scores.get("normalised"),
            # the score spelling_wins weighs (the trie's when it found a word)
            "spelled_normalised": spelled.choice_normalised if spelled.letters else None,
            "loop_normalised": spelled.normalised if spelled.letters else None,
            "alternatives": list(spelled.alternatives), "utterance": utterance,
            "scores": scores, "spelled": spelled}


def fit_margin(spelled: list[dict], answers: list[dict]) -> float:
    """The margin taking the most spelled clips as spelled and no accepted answer."""
    def diff(row):
        if row["spelled_normalised"] is None:
            return -math.inf
        if not row["text"]:
            return math.inf
        g = row["grammar_normalised"]
        return -math.inf if g is None else row["spelled_normalised"] - g

    worst_answer = max([diff(r) for r in answers if r["text"]] or [-math.inf])
    spelled_diffs = sorted(d for d in map(diff, spelled) if d > worst_answer)
    if worst_answer == -math.inf:
        return SPELLING_MARGIN
    if not spelled_diffs or spelled_diffs[0] == math.inf:
        return worst_answer
    return (worst_answer + spelled_diffs[0]) / 2


def _choice_counts(rows: list[dict], margin: float, want_spelled: bool) -> dict:
    taken = [spelling_wins(r["utterance"], r["scores"], r["spelled"], margin) for r in rows]
    accepted = [t for r, t in zip(rows, taken) if r["text"]]
    return {"clips": len(rows), "taken_as_spelled": sum(taken),
            "right": sum(taken) if want_spelled else len(rows) - sum(taken),
            # the grammar accepted these (a refused answer is no sentence either way)
            "grammar_accepted": len(accepted), "accepted_taken_as_spelled": sum(accepted)}


# --- 2. letters to name -------------------------------------------------------------------

def _edit_cost(word: str, letters: str, costs: LetterCosts) -> float:
    distance = letter_distance()
    previous = [j * costs.insert for j in range(len(letters) + 1)]
    for c in word:
        row = [previous[0] + costs.delete]
        for j, heard in enumerate(letters, start=1):
            row.append(min(previous[j] + costs.delete, row[j - 1] + costs.insert,
                           previous[j - 1] + costs.substitute * distance[c, heard]))
        previous = row
    return previous[-1]


def shortlist(alternatives: list[str]) -> list[tuple[int, str, str]]:
    """(rank, letters, word) candidates of one clip, under the default costs."""
    out = []
    for rank, letters in enumerate(alternatives):
        for _, word in nearest_words(letters, LetterCosts(), limit=SHORTLIST):
            out.append((rank, letters, word))
    return out


def rerank(candidates: list[tuple[int, str, str]], costs: LetterCosts) -> str | None:
    priors, floor = unigram_log_probs(), lm_floor()
    best = None
    for rank, letters, word in candidates:
        edit = _edit_cost(word, letters, costs)
        if edit > costs.max_cost * len(word):
            continue
        total = edit + costs.prior * -priors.get(word, floor) + rank * costs.per_rank
        if best is None or total < best[0]:
            best = (total, word)
    return best[1] if best else None


def grid() -> list[LetterCosts]:
    keys = list(GRID)
    return [replace(LetterCosts(), **dict(zip(keys, values)))
            for values in itertools.product(*(GRID[k] for k in keys))]


def fit_costs(rows: list[dict]) -> tuple[LetterCosts, int]:
    """The grid point naming the most training clips right (first of equals)."""
    best, best_right = LetterCosts(), -1
    for costs in grid():
        right = sum(rerank(r["shortlist"], costs) == r["name"] for r in rows)
        if right > best_right:
            best, best_right = costs, right
    return best, best_right



# --- the adapted bench: each voice enrolled as a tutor would ----------------------------

def voice_families_module():
    """audio_fixtures/make_voice_families.py, imported (its synthesize(), voices, mix())."""
    path = PROJECT_DIR / "audio_fixtures" / "make_voice_families.py"
    spec = importlib.util.spec_from_file_location("make_voice_families", path)
    if spec is None or not path.is_file():
        raise DataFileError(f"{path} does not exist; the adapted bench renders enrollment "
                            "with it.")
    if "make_voice_families" in sys.modules:      # imported already (make_spelled.py)
        return sys.modules["make_voice_families"]
    module = importlib.util.module_from_spec(spec)
    # registered before it runs: its dataclasses look their module up there
    sys.modules["make_voice_families"] = module
    try:
        spec.loader.exec_module(module)
    except BaseException:
        del sys.modules["make_voice_families"]
        raise
    return module


def voice_key(row: dict) -> str:
    """A voice as "family voice" ("flite kal16", "espeak en-us+f4")."""
    return f"{row['family']} {row['voice']}"


def enrollment_plan(rows: list[dict], prompts: list[str], families_table: dict) -> dict:
    """voice -> (family, voice, stretch, text) requests reading ``prompts`` once, for every
    voice of ``rows`` that make_voice_families.FAMILIES holds (the others, such as
    make_fixtures.py's espeak-ng voices, cannot be rendered the same way: their clips go
    through the bundled model). The rate rotates over the stretches the fixtures give that
    voice, so the reading covers each rate the clips use."""
    plan: dict[str, list[tuple]] = {}
    for row in rows:
        entry = next((v for v in families_table.get(row.get("family"), ())
                      if v[0] == row.get("voice")), None)
        key = voice_key(row) if entry else None
        if entry is None or key in plan:
            continue
        stretches = entry[2]
        plan[key] = [(row["family"], entry[0], stretches[i % len(stretches)], text)
                     for i, text in enumerate(prompts)]
    return dict(sorted(plan.items()))


def render_enrollment(requests: list[tuple], directory: Path, families) -> Path:
    """The takes of ``requests`` as WAVs plus prompts.tsv in ``directory`` (the layout
    ``read_enrollment`` reads), each clean at the fixtures' level (make_voice_families'
    synthesize() and mix(): the same pad, floor and peak)."""
    directory.mkdir(parents=True, exist_ok=True)
    speech = families.synthesize(requests, checked_text=_enrollment_text)
    for i, request in enumerate(requests):
        family, voice, stretch, text = request
        clip = families.Clip(f"enrollment/{family}-{families.slug(voice)}/{take_file_name(i)}",
                             "enrollment", family, voice, None, stretch, text,
                             families.CLEAN[0], families.CLEAN[1])
        write_wav(directory / take_file_name(i), families.mix(speech[request], clip),
                  families.RATE, bits=16)
    (directory / "prompts.tsv").write_text(prompt_listing([r[3] for r in requests]),
                                           encoding="utf-8")
    return directory


def _enrollment_text(text: str) -> str:
    # load_prompts keeps apostrophes ("it's"); make_voice_families' own check does not
    if not re.fullmatch(r"[a-z']+( [a-z']+)*", text):
        raise ValueError(f"an enrollment sentence is lower-case words only: {text!r}")
    return text


def adapted_models(plan: dict, work: Path, keep: Path | None,
                   progress: Callable[[str], None]) -> dict[str, dict]:
    """voice -> {"model": directory, "adapt_seconds", "reused"}: each voice's enrollment
    rendered under ``work`` and adapted (SpeakerAdapter().fit). A model in ``keep`` of the
    same voice and number of takes is reused (the fit is deterministic: the same
    enrollment gives the same model), and new ones are kept there."""
    families = voice_families_module()
    out = {}
    for n, (key, requests) in enumerate(plan.items(), 1):
        slug = re.sub(r"[^a-z0-9]+", "_", key.lower()).strip("_")
        target = (keep or work / "models") / slug
        done = read_adaptation(target)
        if done and done.get("speaker") == key and done.get("takes") == len(requests):
            out[key] = {"model": target, "adapt_seconds": done.get("seconds"), "reused": True}
            continue
        progress(f"enrolling {n}/{len(plan)}: {key}")
        takes = read_enrollment(render_enrollment(requests, work / "enrollment" / slug,
                                                  families))
        started = time.perf_counter()
        try:
            SpeakerAdapter().fit(takes, target, speaker=key)
        except (ModelError, AudioError) as exc:
            # `kille-voice models adapt` would refuse this tutor's reading the same way
            # (e.g. too many takes not heard as their sentence): the voice stays on the
            # bundled model, and the report says why
            out[key] = {"model": None, "reused": False, "refused": str(exc),
                        "adapt_seconds": round(time.perf_counter() - started, 1)}
            continue
        out[key] = {"model": target, "reused": False,
                    "adapt_seconds": round(time.perf_counter() - started, 1)}
    return out


# --- 3. lessons -----------------------------------------------------------------------------

_QUOTED = re.compile(r"'([^']*)'")


def _proposed(turn) -> str | None:
    """The name a confirming question proposes ("Is it called a kettle?" -> kettle)."""
    if turn.objects:
        return plain_name(turn.objects[0].name)
    return None


def run_lesson(agent: Agent, name: str, learn_wav: Path, spelled_wav: Path,
               grammar: Grammar) -> dict:
    """One lesson (see the module docstring); the outcome and the store's names."""
    agent.show(render_scene([SceneObject(name)], seed=sum(map(ord, name))))
    turns = 1
    (turn,) = agent.handle_wav(learn_wav)
    said_again = False
    ever_wrong: set[str] = set()
    spelled_turns = 0
    # questions answering a spelled turn ("Is it called a kettle?", or "Did you say ...?"
    # when the turn was read as a sentence); one about the learn clip is not counted: it
    # comes before the name is asked for
    confirmations = 0
    after_spelling = False
    while turns < MAX_TURNS:
        stored = [o.name for o in agent.store.objects()]
        ever_wrong |= {n for n in stored if n != name}
        if name in stored:
            break
        answers_spelling, after_spelling = after_spelling, False
        # "Ok, sorry. I forgot about it. What is it called?" (a no after a wrong name was
        # stored) asks for the name too; the bundled model's bench never stored one
        if (turn.act is DialogueAct.ASK_NAME and turn.reply != "type_name_only") or \
                turn.reply == "unlearned_ask":
            (turn,) = agent.handle_wav(spelled_wav)
            spelled_turns += 1
            after_spelling = True
        elif turn.act is DialogueAct.CLARIFY:
            confirmations += answers_spelling
            proposed = _proposed(turn)
            if proposed is None:
                quoted = _QUOTED.search(turn.text)
                intent = grammar.match(quoted.group(1).lower()) if quoted else None
                proposed = plain_name((intent.slots.get("object") or "") if intent else "")
            (turn,) = agent.handle_text("yes" if proposed == name else "no")
        elif turn.act in (DialogueAct.LEARNED, DialogueAct.RELABELED):
            (turn,) = agent.handle_text("no")       # stored under a wrong name: take it back
        elif turn.act is DialogueAct.NOT_UNDERSTOOD and not said_again:
            said_again = True
            (turn,) = agent.handle_wav(learn_wav)
        else:
            break
        turns += 1
    stored = [(o.name, o.samples) for o in agent.store.objects()]
    ever_wrong |= {n for n, _ in stored if n != name}
    outcome = ("right" if stored == [(name, 1)] else
               "wrong" if stored else "not_stored")
    return {"outcome": outcome, "turns": turns, "spelled_turns": spelled_turns,
            "confirmations": confirmations,
            "stored": stored, "ever_wrong": sorted(ever_wrong), "last_reply": turn.text}


# Why a lesson was not right, from its spelled clip's decode (first cause that holds):
# the name is not among the letter trie's words; the trie heard no word; it heard another
# word; it heard the name but the turn was taken as the grammar's sentence (the choice);
# else the lesson went wrong later (the lookup or the dialogue).
MISS_CAUSES = ("outside_vocabulary", "trie_no_word", "trie_other_word", "choice", "later")


def _miss(row: dict, lesson: dict, margin: float, vocabulary: frozenset[str]) -> dict:
    spelled = row["spelled"]
    out = {"trie_word": spelled.lexicon_word,
           "taken_as_spelled": spelling_wins(row["utterance"], row["scores"], spelled,
                                             margin)}
    if lesson["outcome"] == "right":
        return out
    cause = ("outside_vocabulary" if row["name"] not in vocabulary else
             "trie_no_word" if not spelled.lexicon_word else
             "trie_other_word" if spelled.lexicon_word != row["name"] else
             "choice" if not out["taken_as_spelled"] else "later")
    return {**out, "miss": cause}


# The clip sets: the 16 names every choice was made on, and 48 names written blind
# (make_spelled.py --set heldout) to score those choices on.
SETS = ("spelled", "heldout")


def run_spelling_bench(progress: Callable[[str], None] = lambda text: None,
                       clip_set: str = "spelled", adapted: bool = False,
                       keep_models: Path | None = None) -> dict:
    """``clip_set`` "heldout": the lessons are those of voices/spelled_heldout/ (names
    never used for any choice), and each fold's margin and letter costs are fitted on the
    other two families' clips of voices/spelled/, so that both the names and the voice
    family are held out.

    ``adapted``: every voice of the clips is first enrolled as a tutor would be (its
    reading of grammars/enrollment.txt rendered now, ``adapted_models``), and each clip is
    decoded by the engine and speller of its voice's model; a lesson runs on its spelled
    clip's voice's model (its learn clip too). ``keep_models``: where adapted models are
    kept and reused between runs."""
    if clip_set not in SETS:
        raise ValueError(f"the clip set is one of {', '.join(SETS)}")
    if keep_models is not None and not adapted:
        raise ValueError("keep_models only applies to the adapted bench")
    voices = voices_dir()
    fit_rows = _manifest(voices / "spelled" / "manifest.json")
    spelled_rows = fit_rows if clip_set == "spelled" else \
        _manifest(voices / "spelled_heldout" / "manifest.json")
    voice_rows = _manifest(voices / "manifest.json")
    answers = [r for r in voice_rows if r["set"] == "known" and r["family"] in FAMILIES
               and r["intent"] in ANSWER_INTENTS and r["format"] == "16k_mono_s16"]
    # make_fixtures.py's espeak-ng clips hold the shortest answers ("yes", "no", "correct"),
    # which voices/known/ lacks; they count as espeak-ng's (paths relative to voices/).
    answers += [{**r, "file": f"../{r['file']}", "family": "espeak"}
                for r in _manifest(voices.parent / "manifest.json")
                if r.get("intent") in ANSWER_INTENTS]
    grammar = Grammar.load()
    started = time.perf_counter()
    engine = SphinxEngine(grammar)
    speller = SpellingDecoder(engine.settings)
    decoded: dict[str, dict] = {}
    to_decode = list({r["file"]: r for r in spelled_rows + fit_rows + answers}.values())
    # voice -> (engine, speller) of its adapted model (adapted bench only)
    tutors: dict[str, tuple[SphinxEngine, SpellingDecoder]] = {}
    adapted_report: dict = {}
    work = tempfile.TemporaryDirectory(prefix="kille-bench-spelling-") if adapted else None
    if adapted:
        prompts = load_prompts()
        plan = enrollment_plan(to_decode, prompts, voice_families_module().FAMILIES)
        t0 = time.perf_counter()
        models = adapted_models(plan, Path(work.name), keep_models, progress)
        for key, m in models.items():
            if m["model"] is None:
                continue
            e = SphinxEngine(grammar, SphinxSettings(acoustic_model=str(m["model"])))
            tutors[key] = (e, SpellingDecoder(e.settings))
        adapted_report = {
            "voices": {k: {"adapt_seconds": m["adapt_seconds"], "reused": m["reused"],
                           **({"refused": m["refused"]} if "refused" in m else {})}
                       for k, m in models.items()},
            "voices_enrolled": len(tutors),
            "adapt_seconds": round(sum(m["adapt_seconds"] or 0.0 for m in models.values()), 1),
            "enrollment_seconds": round(time.perf_counter() - t0, 1),
            "enrollment_sentences": len(prompts)}

    def tutor(row: dict) -> tuple[SphinxEngine, SpellingDecoder]:
        return tutors.get(voice_key(row), (engine, speller))

    for i, row in enumerate(to_decode):
        progress(f"decoding {i + 1}/{len(to_decode)}: {row['file']}")
        decoded[row["file"]] = {**row, **decode_both(*tutor(row), voices / row["file"])}
    for row in {r["file"]: r for r in spelled_rows + fit_rows}.values():
        decoded[row["file"]]["shortlist"] = shortlist(decoded[row["file"]]["alternatives"])
    report: dict = {"set": clip_set, "clips": len(spelled_rows), "answers": len(answers),
                    "vocabulary": {"kind": speller.vocabulary_kind,
                                   "words": len(speller.vocabulary())},
                    "folds": {}}
    vocabulary = frozenset(w for w, _ in speller.vocabulary())
    for held in FAMILIES:
        train_s = [decoded[r["file"]] for r in fit_rows if r["family"] != held]
        train_a = [decoded[r["file"]] for r in answers if r["family"] != held]
        test_s = [decoded[r["file"]] for r in spelled_rows if r["family"] == held]
        test_a = [decoded[r["file"]] for r in answers if r["family"] == held]
        margin = fit_margin(train_s, train_a)
        costs, train_right = fit_costs(train_s)
        fold = {
            "tuned_on": [f for f in FAMILIES if f != held], "scored_on": held,
            "tuned_on_names": "spelled", "scored_on_names": clip_set,
            "margin": round(margin, 3),
            "costs": {k: getattr(costs, k) for k in GRID},
            "choice": {"spelled": _choice_counts(test_s, margin, True),
                       "answers": _choice_counts(test_a, margin, False)},
            "letters_exact": sum(r["alternatives"][:1] == [r["name"]] for r in test_s),
            "name_right_top1": sum(rerank(r["shortlist"], costs) == r["name"]
                                   for r in test_s),
            "name_right_train": train_right, "train_clips": len(train_s),
        }
        lessons = []
        with tempfile.TemporaryDirectory() as tmp:
            for r in test_s:
                progress(f"lesson {held}: {r['file']}")
                lesson_engine, lesson_speller = tutor(r)
                with KnowledgeStore(Path(tmp) / f"{Path(r['file']).stem}.sqlite3") as store, \
                        Agent(store, engine=lesson_engine, speller=lesson_speller) as agent:
                    agent.spelling_margin, agent.letter_costs = margin, costs
                    lesson = run_lesson(agent, r["name"], voices / r["learn_clip"],
                                        voices / r["file"], grammar)
                lessons.append({"file": r["file"], "name": r["name"], "noise": r["noise"],
                                "letters": r["alternatives"][:1], **lesson,
                                **_miss(r, lesson, margin, vocabulary)})
        counts = {k: sum(x["outcome"] == k for x in lessons)
                  for k in ("right", "wrong", "not_stored")}
        asked = [x for x in lessons if x["spelled_turns"]]
        fold["lessons"] = {**counts, "of": len(lessons),
                           # lessons where the agent asked for the name (so it was spelled),
                           # also after two refused learn clips (policy._offer_spelling)
                           "asked_for_name": len(asked),
                           "right_when_asked": sum(x["outcome"] == "right" for x in asked),
                           "right_rate": ratio(counts["right"], len(lessons)),
                           # issue 12's goal counts a lesson right after at most one
                           # confirming question; a second spelling asks a second one
                           "right_after_one_confirmation": sum(
                               x["outcome"] == "right" and x["confirmations"] <= 1
                               for x in lessons),
                           "ever_wrong_in_store": sum(bool(x["ever_wrong"]) for x in lessons),
                           "mean_turns": round(sum(x["turns"] for x in lessons)
                                               / max(1, len(lessons)), 2),
                           "spelled_turns": sum(x["spelled_turns"] for x in lessons)}
        fold["misses"] = {cause: sum(x.get("miss") == cause for x in lessons)
                          for cause in MISS_CAUSES}
        fold["lesson_rows"] = lessons
        report["folds"][held] = fold
    totals = {k: sum(f["lessons"][k] for f in report["folds"].values())
              for k in ("right", "wrong", "not_stored", "of", "ever_wrong_in_store",
                        "asked_for_name", "right_when_asked", "right_after_one_confirmation")}
    # What ships (asr.spelling.SPELLING_MARGIN, spelled_names.LetterCosts): fitted on all
    # three families; the figures above are the held-out ones.
    every_s = [decoded[r["file"]] for r in fit_rows]
    costs, right = fit_costs(every_s)
    report["fitted_on_all"] = {
        "margin": round(fit_margin(every_s, [decoded[r["file"]] for r in answers]), 3),
        "costs": {k: getattr(costs, k) for k in GRID}, "name_right": right}
    report["held_out_total"] = {**totals, "right_rate": ratio(totals["right"], totals["of"])}
    report["seconds"] = round(time.perf_counter() - started, 1)
    # CPU of one spelling decode (trie, loop and phone loop); the first decode of the
    # process also builds the letter trie, whose CPU is reported apart.
    spelled_cpu = [decoded[r["file"]]["spelling_cpu_seconds"] for r in spelled_rows]
    report["spelling_cpu"] = {
        "trie_build_seconds": round(speller.trie_build_seconds or 0.0, 2),
        "mean_seconds": round(sum(spelled_cpu) / max(1, len(spelled_cpu)), 2),
        "max_seconds": round(max(spelled_cpu, default=0.0), 2)}
    if adapted:
        learn_voice = {r["file"]: r for r in voice_rows}
        report["adapted"] = {
            **adapted_report,
            # decoded with the bundled model: their voice is not one make_voice_families
            # renders (make_fixtures.py's espeak-ng answers)
            "clips_bundled_model": sum(voice_key(r) not in tutors for r in to_decode),
            "clips_adapted_model": sum(voice_key(r) in tutors for r in to_decode),
            # a lesson's learn clip of another voice than its spelled clip (the 16 names'
            # learn clips are voices/new_names/ ones of the same family) is decoded with the
            # spelled clip's voice's model, as one tutor's lesson would be
            "learn_clips_of_another_voice": sum(
                voice_key(learn_voice.get(r["learn_clip"], r)) != voice_key(r)
                for r in spelled_rows),
            # each voice's speller builds its letter trie on its first decode, one of the
            # spelled clips' (the plain bench builds one, reported in spelling_cpu)
            "trie_build_seconds": round(sum(sp.trie_build_seconds or 0.0
                                            for _, sp in tutors.values()), 2)}
        for e, sp in tutors.values():
            e.close()
        work.cleanup()
    return report


def format_report(report: dict) -> str:
    lines = [f"bench spelling ({report['set']}; letter trie: {report['vocabulary']['words']} "
             f"{report['vocabulary']['kind']} words): {report['clips']} spelled clips, "
             f"{report['answers']} answer "
             f"sentences; every figure scored on the family held out (tuned on the others)"]
    for held, f in report["folds"].items():
        L, c = f["lessons"], f["choice"]
        lines.append(
            f"  {held:9s} lessons right {L['right']}/{L['of']} "
            f"({L['right_after_one_confirmation']} after one confirmation; "
            f"{L['right_when_asked']} of "
            f"{L['asked_for_name']} asked for the name), wrong stored {L['wrong']}, "
            f"not stored {L['not_stored']}, ever wrong in store {L['ever_wrong_in_store']}, "
            f"turns {L['mean_turns']}; spelled taken {c['spelled']['taken_as_spelled']}/"
            f"{c['spelled']['clips']}, accepted answers taken as spelled "
            f"{c['answers']['accepted_taken_as_spelled']}/{c['answers']['grammar_accepted']}"
            f"; letters exact {f['letters_exact']}, name top-1 "
            f"{f['name_right_top1']} (margin {f['margin']}, costs {f['costs']}); misses "
            f"{f['misses']}")
    t = report["held_out_total"]
    lines.append(f"  held out, all families: right {t['right']}/{t['of']} "
                 f"({t['right_after_one_confirmation']} after one confirmation), "
                 f"wrong {t['wrong']}, "
                 f"not stored {t['not_stored']}; asked for the name in {t['asked_for_name']}, "
                 f"right {t['right_when_asked']} of those ({report['seconds']} s)")
    lines.append(f"  spelling decode CPU: {report['spelling_cpu']}")
    if "adapted" in report:
        a = report["adapted"]
        refused = {k: v["refused"] for k, v in a["voices"].items() if "refused" in v}
        lines.append(f"  adapted to {a['voices_enrolled']} of {len(a['voices'])} voices "
                     f"(refused: {refused or 'none'}; {a['enrollment_sentences']} "
                     f"enrollment sentences each, {a['adapt_seconds']} s adapting); "
                     f"{a['clips_adapted_model']} clips decoded with their voice's model, "
                     f"{a['clips_bundled_model']} with the bundled one; "
                     f"{a['learn_clips_of_another_voice']} learn clips of another voice")
    lines.append(f"  fitted on all families (shipped): {report['fitted_on_all']}")
    return "\n".join(lines)
