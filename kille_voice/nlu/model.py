"""Which intent a free sentence has: a classifier trained from the templates at start.

Training sentences are the templates (grammar + paraphrases.txt) with their slots filled
from the grammar's names and a list of made-up ones, so the classifier learns the words
around a name and not the names. Features are word 1-2-grams and character 2-4-grams
within words (TF-IDF): the words carry the command, the character n-grams carry typos
and inflections ("forgett", "recognise"). The model is logistic regression, so its output
is a probability over the intents and the explicit "ood" class (paraphrases.txt's ood
lines: sentences not meant for the agent).

It trains in about a second and is kept per process for each set of templates; nothing is
written to disk (no pickles), so a changed grammar or paraphrase file is always used.

Tried and dropped: a LinearSVC (no probabilities; Platt scaling on this little data
overfits), and per-intent n-gram language models scored hassil-style (close to the
classifier on the dev split but no out-of-domain class, so "switch off the radio" needed a
hand-set threshold per intent).
Tried and dropped on writers K-M (issue 13.1, third round; figures with the parser of
that round): a fixed number of samples per line instead of MAX_SAMPLES_PER_INTENT split
among an intent's lines (12 and 20 a line: A-J 89.9 -> 89.1 and 88.7%, one more harmful
reading at 12), and a random fill seeded per line, so a new line changes no other line's
samples (A-J 89.9 -> 89.4% with the same lines: the readings at the edges move with the
samples). Both would make paraphrase lines cheaper to add; neither was kept as it lowered
A-J.
Tried and dropped on writers N-T (2026-12-16, parser at 956303c's rules): every labelled
sentence of writers A-M and the dev split turned into a paraphrase line (its slot values
replaced by their markers: 779 lines, or 446 from one-clause sentences only). Scored on
N-T, which none of them came from: 81.4% -> 82.0% either way (out-of-domain accepts 31 ->
26), while A-M, now read from their own lines, rose to 95.0% and read 6 changes they did
not mean at 0.95 instead of 2. What a writer says does not carry over to the next writer
as lines, any more than as rules.
Tried and dropped on writers A-AN (2026-12-17, all of them tuned on or read): a second
probability per candidate reading, of the sentence with that reading's names replaced by a
training name ("rename the cat to maneki neko" is 0.53 rename, "rename the lamp to teapot"
0.90), the larger of the two weighed by the fit. With the new names replaced 1742 -> 1746
of 1979 right and 18 -> 20 out-of-domain lines read as a change; with every name replaced
1748 and 20. The names are evidence too ("forget about the meeting" is out of domain by
its name), and the readings it would save are mostly changes of names never taught, which
the unknown-name factor keeps under the floor anyway.
"""

from __future__ import annotations

import random
import threading
from typing import Sequence

import numpy as np

from kille_voice.nlu.templates import MARKERS, OOD, Template

# Names for the slots while training; made up or generic, so no name is special.
PLACEHOLDER_NAMES = (
    "lamp", "teapot", "zorblax", "mug", "coffee mug", "teddy bear", "pen", "remote control",
    "stapler", "spoon", "glass", "plant", "wallet", "key", "phone", "toy car", "ball",
    "scissors", "hat", "candle", "water bottle", "orange", "tomato", "fork", "plate",
    "kettle", "bowl", "clock", "brush", "jar")
NEW_RELATIONS = ("on top of", "under", "inside", "next to", "behind", "above", "beside")
ANY_FILLERS = ("thing", "that one", "something else", "the other one", "a cup", "ten minutes",
               "tomorrow", "the red one", "it", "milk")
DETERMINERS = ("", "", "a ", "the ", "my ", "this ", "a big ", "the red ", "an old ")
FILLS_PER_TEMPLATE = 2
MAX_SAMPLES_PER_INTENT = 400
SEED = 13
# Inverse regularisation strength of the logistic regression (tuned on the dev split).
REGULARISATION = 4.0


def fill(template: Template, objects: Sequence[str], relations: Sequence[str],
         rng: random.Random) -> str:
    words = []
    for word in template.words:
        if word == "{relation}":
            words.append(rng.choice(relations))
        elif word == "{any}":
            # Names too: "is this a book" is a question whatever the last words are.
            words.append(rng.choice(ANY_FILLERS) if rng.random() < 0.5 else
                         rng.choice(DETERMINERS) + rng.choice(objects))
        elif word in MARKERS:
            words.append(rng.choice(DETERMINERS) + rng.choice(objects))
        else:
            words.append(word)
    return " ".join(words)


def training_set(templates: Sequence[Template], objects: Sequence[str],
                 relations: Sequence[str], seed: int = SEED) -> tuple[list[str], list[str]]:
    rng = random.Random(seed)
    names = list(dict.fromkeys(list(objects) + list(PLACEHOLDER_NAMES)))
    rels = list(dict.fromkeys(list(relations) + list(NEW_RELATIONS)))
    # Each line of paraphrases.txt (and each opening of a grammar sentence) gets the same
    # share of its intent's samples, so a line with many alternatives does not drown the
    # others: "(do | can | could) you (know | tell me | ...) what ..." expands to 288.
    by_intent: dict[str, dict[tuple, list[Template]]] = {}
    for template in templates:
        key = (template.source, template.line) if template.line else (
            template.source, template.fixed[:2])
        by_intent.setdefault(template.intent, {}).setdefault(key, []).append(template)
    texts, labels = [], []
    for intent, lines in sorted(by_intent.items()):
        quota = max(2, MAX_SAMPLES_PER_INTENT // len(lines))
        for key in sorted(lines, key=repr):
            group = lines[key]
            count = min(quota, FILLS_PER_TEMPLATE * len(group))
            for k in range(count):
                template = group[k] if k < len(group) and count >= len(group) else rng.choice(group)
                texts.append(fill(template, names, rels, rng))
                labels.append(intent)
    return texts, labels


def _bounded(text: str) -> str:
    """The sentence between start and end marks, so that word order at the edges is a
    feature: "is this a ..." (a question) against "this is a ..." (a statement)."""
    return f"<s> {text} </s>"


class IntentClassifier:
    """Probabilities of the intents (and "ood") for a sentence."""

    def __init__(self, templates: Sequence[Template], objects: Sequence[str],
                 relations: Sequence[str]):
        # lazy: heavy (scikit-learn and SciPy take ~1 s to import; only parsing needs them)
        from scipy import sparse  # lazy: heavy
        from sklearn.feature_extraction.text import TfidfVectorizer  # lazy: heavy
        from sklearn.linear_model import LogisticRegression  # lazy: heavy
        from threadpoolctl import threadpool_limits  # lazy: heavy

        texts, labels = training_set(templates, objects, relations)
        if len(set(labels)) < 2:
            raise ValueError("the classifier needs templates of at least two intents")
        self._vectorizers = (
            TfidfVectorizer(analyzer="word", ngram_range=(1, 2), sublinear_tf=True,
                            token_pattern=r"[^ ]+"),
            TfidfVectorizer(analyzer="char_wb", ngram_range=(2, 4), sublinear_tf=True,
                            min_df=2))
        bounded = [_bounded(t) for t in texts]
        matrix = sparse.hstack([v.fit_transform(bounded) for v in self._vectorizers]).tocsr()
        # C from the dev split (tests/data/nlu_dev.tsv): of 1, 4, 10 and 64, 4 passed every
        # TYPED sentence with the best dev accuracy (1 accepted fewer ood). One BLAS
        # thread: with several, the machine's other work made training 8x slower.
        model = LogisticRegression(C=REGULARISATION, max_iter=2000, tol=1e-3,
                                   class_weight="balanced")
        with threadpool_limits(1):
            model.fit(matrix, labels)
        self.classes = tuple(str(c) for c in model.classes_)
        self.samples = len(texts)
        # Scoring one sentence by hand (dict look-ups and one small matrix product) takes
        # about 0.2 ms; sklearn's transform + predict_proba on one row took 8 ms.
        self._analyzers = tuple(v.build_analyzer() for v in self._vectorizers)
        self._vocabularies = tuple(v.vocabulary_ for v in self._vectorizers)
        self._idf = tuple(v.idf_ for v in self._vectorizers)
        offset = len(self._vocabularies[0])
        self._offsets = (0, offset)
        self._weights = np.ascontiguousarray(model.coef_.T)      # features x classes
        self._bias = model.intercept_.copy()
        self._np = np

    def probabilities(self, text: str) -> dict[str, float]:
        np = self._np
        scores = self._bias.copy()
        for analyzer, vocabulary, idf, offset in zip(self._analyzers, self._vocabularies,
                                                     self._idf, self._offsets):
            counts: dict[int, int] = {}
            for gram in analyzer(_bounded(text)):
                index = vocabulary.get(gram)
                if index is not None:
                    counts[index] = counts.get(index, 0) + 1
            if not counts:
                continue
            indices = np.fromiter(counts, dtype=np.int64, count=len(counts))
            values = (1.0 + np.log(np.fromiter(counts.values(), dtype=float,
                                               count=len(counts)))) * idf[indices]
            values /= np.sqrt(values @ values)
            scores += values @ self._weights[indices + offset]
        scores -= scores.max()
        exp = np.exp(scores)
        exp /= exp.sum()
        return {c: float(p) for c, p in zip(self.classes, exp)}


_CACHE: dict[tuple, IntentClassifier] = {}
_LOCK = threading.Lock()


def classifier_for(templates: Sequence[Template], objects: Sequence[str],
                   relations: Sequence[str]) -> IntentClassifier:
    """One trained classifier per set of templates and base vocabulary, per process."""
    key = (tuple((t.intent, t.words) for t in templates), tuple(objects), tuple(relations))
    with _LOCK:
        found = _CACHE.get(key)
        if found is None:
            found = IntentClassifier(templates, objects, relations)
            if len(_CACHE) > 8:
                _CACHE.clear()
            _CACHE[key] = found
        return found


__all__ = ["IntentClassifier", "classifier_for", "training_set", "OOD"]
