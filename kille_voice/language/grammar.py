"""The tutor's grammar: one JSGF file plus the object and relation vocabulary.

``Grammar`` is a value. Both speech engines take their search from it (``to_jsgf`` for
PocketSphinx, ``phrases`` for Vosk) and the intent parser reads sentences with ``match``,
so what can be heard and what is understood never drift apart. Teaching a new name gives
a new value (``with_vocabulary``); nothing is changed in place.

Tags in the file say what a sentence means: ``{intent=NAME}`` names one of
``messages.INTENTS`` and ``{slot=NAME}`` marks the words of the unit before it as a slot.
"""

from __future__ import annotations

import dataclasses
import re
from pathlib import Path
from dataclasses import dataclass
from typing import Iterable, Iterator, Mapping, NamedTuple, Sequence

from kille_voice import config
from kille_voice.errors import GrammarError
from kille_voice.language import jsgf
from kille_voice.language.files import read_text
from kille_voice.language.names import grammar_name, normalize_words
from kille_voice.language.relations import RELATIONS_FILE, read_relation_pairs
from kille_voice.messages import INTENTS, Intent

GRAMMAR_FILE = "kille.jsgf"
OBJECTS_FILE = "objects.txt"

VOCABULARY_RULES = ("object", "relation")
# The relations of the thesis, used when relations.tsv is missing.
THESIS_RELATIONS = ("to the left of", "to the right of", "in front of", "behind", "near",
                    "close to")
# Longer input than this cannot be a command; stop before matching work grows with it.
MAX_WORDS = 64

@dataclass(frozen=True)
class Transcript:
    """A whole sentence of a grammar without {intent=...} tags: words and nothing meant.
    Shaped like an Intent (name None, no slots) so code that asks ``intent.name`` works."""

    text: str
    name: None = None
    slots: Mapping[str, str] = dataclasses.field(default_factory=dict)
    confidence: float = 1.0


class Grammar:
    """A loaded grammar with its vocabulary; immutable."""

    def __init__(self, source: jsgf.JsgfGrammar, objects: Sequence[str] = (),
                 relations: Sequence[str] = (), check_size: bool = False):
        self._source = source
        # The project's names go only into a grammar that has the rules for them: a
        # foreign grammar (cards, digits) is decoded as its author wrote it.
        self._uses = tuple(name for name in VOCABULARY_RULES if uses_rule(source, name))
        self._objects = tuple(dict.fromkeys(objects)) if "object" in self._uses else ()
        self._relations = tuple(dict.fromkeys(relations)) if "relation" in self._uses else ()
        self.tagged = has_intent_tags(source)
        # Grammar words are spelled the way input is normalised ("what's" -> what is), so
        # every sentence the engines can return is one that ``match`` reads; identical
        # alternatives are written once (see jsgf.deduplicated).
        self._rules: dict[str, jsgf.Expansion] = {
            name: jsgf.deduplicated(_normalised(rule.expansion))
            for name, rule in source.rules.items()}
        for rule_name, names in zip(VOCABULARY_RULES, (self._objects, self._relations)):
            if rule_name in self._uses:
                self._rules[rule_name] = _choice(names)
        self._top = _choice_of([jsgf.RuleRef(r.name) for r in source.public_rules])
        if check_size:
            # Before anything walks the sentences: rules that double each other
            # (<b> = <a> <a>; <c> = <b> <b>; ...) are refused here, in linear time.
            _check_size(source, self._rules, self._top)
        self._max_words = min(MAX_WORDS, jsgf.longest(self._top, self._rules))
        self._words: frozenset[str] | None = None

    # --- building ---------------------------------------------------------------------

    @classmethod
    def load(cls, path: str | Path | None = None, objects_path: str | Path | None = None,
             relations_path: str | Path | None = None) -> "Grammar":
        """Read a JSGF file (default grammars/kille.jsgf) and its vocabulary files.

        objects.txt and relations.tsv are looked for beside the grammar file, then in the
        project's grammars/ directory; without relations.tsv the thesis relations are used.
        """
        grammar_path = Path(path) if path is not None else config.grammars_dir() / GRAMMAR_FILE
        text = read_text(grammar_path)
        source = jsgf.parse_jsgf(text, str(grammar_path), provided=VOCABULARY_RULES,
                                 loader=_import_loader(grammar_path.parent))
        _check_tags(source)
        objects = list(_initial_words(source, "object"))
        relations = list(_initial_words(source, "relation"))
        if uses_rule(source, "object"):
            obj_file = _beside(grammar_path, objects_path, OBJECTS_FILE)
            if obj_file is not None:
                objects += read_objects(obj_file)
        if uses_rule(source, "relation"):
            rel_file = _beside(grammar_path, relations_path, RELATIONS_FILE)
            if rel_file is not None:
                relations += read_relations(rel_file)
            elif not relations:
                relations += THESIS_RELATIONS
        return cls(source, objects, relations, check_size=True)

    @classmethod
    def from_string(cls, text: str, objects: Sequence[str] = (), relations: Sequence[str] = (),
                    path: str = "<string>") -> "Grammar":
        source = jsgf.parse_jsgf(text, path, provided=VOCABULARY_RULES)
        _check_tags(source)
        return cls(source, list(_initial_words(source, "object")) + [
            _checked_name(o, "object") for o in objects],
            list(_initial_words(source, "relation")) + [
            _checked_name(r, "relation") for r in relations], check_size=True)

    def with_vocabulary(self, objects: Iterable[str] = (), relations: Iterable[str] = (),
                        strict: bool = False) -> "Grammar":
        """A new grammar whose <object> and <relation> also hold these names.

        A name that cannot be a word sequence of the grammar ("<b>", "a|b") is left out,
        so one odd name in the knowledge store cannot stop the recogniser; with
        ``strict`` it raises GrammarError instead (see ``unusable_names``).
        """
        if strict:
            new_objects = [_checked_name(o, "object") for o in objects]
            new_relations = [_checked_name(r, "relation") for r in relations]
        else:
            new_objects = [c for c in map(grammar_name, objects) if c is not None]
            new_relations = [c for c in map(grammar_name, relations) if c is not None]
        if "object" not in self._uses:
            new_objects = []
        if "relation" not in self._uses:
            new_relations = []
        if (set(new_objects) <= set(self._objects)
                and set(new_relations) <= set(self._relations)):
            return self
        return Grammar(self._source, self._objects + tuple(new_objects),
                       self._relations + tuple(new_relations))

    def with_taught_names(self, objects_newest_first: Iterable[str],
                          relations: Iterable[str] = (), most: int | None = None) -> "Grammar":
        """The speech recogniser's grammar: ``with_vocabulary`` of every relation but of
        only the most recently taught object names (``names_to_listen_for``; at most
        ``most``, default MAX_TAUGHT_NAMES), since decoding time grows with every name."""
        chosen = names_to_listen_for(objects_newest_first, self._objects,
                                     MAX_TAUGHT_NAMES if most is None else most)
        return self.with_vocabulary(chosen.heard, relations)

    @staticmethod
    def unusable_names(names: Iterable[str]) -> list[str]:
        """The names that cannot become words of a grammar (the agent can say so)."""
        return [n for n in names if grammar_name(n) is None]

    # --- reading ----------------------------------------------------------------------

    @property
    def name(self) -> str:
        return self._source.name

    @property
    def path(self) -> str | None:
        return self._source.path

    @property
    def objects(self) -> tuple[str, ...]:
        return self._objects

    @property
    def relations(self) -> tuple[str, ...]:
        return self._relations

    def sentences(self) -> Iterator[str]:
        """Every sentence of the grammar, once each (a repeat is expanded once)."""
        seen: set[tuple[str, ...]] = set()
        for words in jsgf.expand(self._top, self._rules):
            if words and words not in seen:
                seen.add(words)
                yield " ".join(words)

    def phrases(self, compact: bool = False) -> list[str]:
        """Vosk's phrase-list form: every sentence as one string.

        Sentences with two <object> slots grow with the square of the vocabulary. With
        ``compact`` each sentence pattern appears once per vocabulary entry and slot (the
        other slots keep their first entry): every word pair of the full list is still in
        it, which is what Vosk's language model is built from, but the list grows linearly.
        """
        if not compact:
            return list(self.sentences())
        marks = {name: f"\x00{name}" for name in VOCABULARY_RULES}
        rules = dict(self._rules)
        for name, mark in marks.items():
            rules[name] = jsgf.Word(mark) if self._vocabulary_of(name) else jsgf.RuleRef("VOID")
        out: dict[str, None] = {}
        for template in jsgf.expand(self._top, rules):
            slots = [i for i, w in enumerate(template) if w.startswith("\x00")]
            choices = [self._vocabulary_of(template[i][1:]) for i in slots]
            first = [c[0] for c in choices]
            variants = [first] + [first[:k] + [value] + first[k + 1:]
                                  for k, values in enumerate(choices) for value in values[1:]]
            # Two slots side by side ("is the <object> <relation> the ...") make word pairs
            # across them: every combination of those two (objects x relations in
            # check_relation), the rest of the sentence still at its first entries.
            for k in range(len(slots) - 1):
                if slots[k + 1] == slots[k] + 1:
                    variants += [first[:k] + [a, b] + first[k + 2:]
                                 for a in choices[k] for b in choices[k + 1]]
            for values in variants:
                words = list(template)
                for i, value in zip(slots, values):
                    words[i] = value
                out.setdefault(" ".join(words), None)
        return list(out)

    def templates(self) -> list[tuple[str, tuple[str, ...]]]:
        """Every sentence pattern with its intent: (intent, words), where a vocabulary slot
        is one marker word "{object}", "{relation}", "{source}", ... named by its
        {slot=NAME} tag ("{any}" for an untagged <object>/<relation>). Sentences without an
        intent tag are left out. This is the intent parser's training data: it stays small
        (vocabulary is not multiplied in) and follows the grammar file as it changes."""
        out: dict[tuple[str, tuple[str, ...]], None] = {}
        for intent, words in _templates(self._top, self._rules, None, 0):
            if intent is not None and words:
                out.setdefault((intent, words), None)
        return list(out)

    def _vocabulary_of(self, rule_name: str) -> tuple[str, ...]:
        return self._objects if rule_name == "object" else self._relations

    def vocabulary(self) -> set[str]:
        """Every word a sentence can contain (what a recogniser's dictionary needs)."""
        return jsgf.words_of(self._top, self._rules)

    def to_jsgf(self) -> str:
        """Complete JSGF text with the vocabulary written in, for PocketSphinx."""
        lines = ["#JSGF V1.0;", "",
                 f"// Generated by kille-voice from {self.path or 'a grammar string'} with "
                 f"{len(self._objects)} objects and {len(self._relations)} relations.",
                 f"grammar {self.name};", ""]
        public = self._source.public_rules
        # PocketSphinx searches the first public rule only; several become one.
        if len(public) > 1:
            lines.append(f"public <kille_sentence> = {jsgf.render(self._top)};")
        for name, rule in self._source.rules.items():
            if name in VOCABULARY_RULES:
                continue
            prefix = "public " if rule.public and len(public) == 1 else ""
            lines.append(f"{prefix}<{name}> = {jsgf.render(self._rules[name])};")
        for name in VOCABULARY_RULES:
            if name in self._uses:
                lines.append(f"<{name}> = {jsgf.render(self._rules[name])};")
        return "\n".join(lines) + "\n"

    def _searchable(self, text: str) -> list[str] | None:
        """``text``'s words when the rules could hold them; None when it is empty, longer
        than any sentence, or has a word no sentence has (no need to search the rules)."""
        words = normalize_words(text)
        if not words or len(words) > self._max_words:
            return None
        if self._words is None:
            self._words = frozenset(self.vocabulary())
        return words if self._words.issuperset(words) else None

    def heard(self, text: str):
        """What the engines accept: the Intent of a sentence of a tagged grammar, a
        Transcript (the sentence, name None) for a grammar without {intent=...} tags, or
        None when ``text`` is not a whole sentence of the grammar."""
        if self.tagged:
            return self.match(text)
        words = self._searchable(text)
        if words is None:
            return None
        for end, _ in jsgf.parses(self._top, self._rules, words):
            if end == len(words):
                return Transcript(" ".join(words))
        return None

    def continues(self, text: str) -> bool:
        """Whether a longer sentence of the grammar starts with ``text``'s words ("yes" goes
        on as "yes it is", "this is a paint" as "this is a paint can"); False for words no
        sentence starts with. The live endpointer ends an utterance early only on a whole
        sentence that does not go on (``live.prehear``)."""
        words = self._searchable(text)
        if words is None or len(words) >= self._max_words:
            return False
        probe = words + [jsgf.MORE_WORDS]
        return any(end == len(probe) for end, _ in jsgf.parses(self._top, self._rules, probe))

    def match(self, text: str) -> Intent | None:
        """The intent and slots of an in-grammar sentence; None when it is not one."""
        words = self._searchable(text)
        if words is None:
            return None
        for end, captures in jsgf.parses(self._top, self._rules, words):
            if end != len(words):
                continue
            intent, slots = None, {}
            for tag, start, stop in captures:
                key, _, value = tag.partition("=")
                key, value = key.strip(), value.strip()
                if key == "intent":
                    intent = value
                elif key == "slot":
                    slots[value] = " ".join(words[start:stop])
            if intent is not None:
                return Intent(intent, slots, 1.0, " ".join(words))
        return None

    def __repr__(self) -> str:
        return (f"Grammar({self.path!r}, objects={len(self._objects)}, "
                f"relations={len(self._relations)})")


# --- helpers ----------------------------------------------------------------------------

# Templates of one rule are enumerated; past this many a rule is too open to be training
# data and is left out (kille.jsgf's largest rule has a few dozen).
MAX_TEMPLATES_PER_NODE = 20_000


def _templates(node: jsgf.Expansion, rules: dict, intent: str | None,
               depth: int) -> list[tuple[str | None, tuple[str, ...]]]:
    """(intent, words) for every way through ``node``, vocabulary slots as markers."""
    if depth > jsgf.MAX_DEPTH:
        return []
    if isinstance(node, jsgf.Word):
        return [(intent, (node.text,))]
    if isinstance(node, jsgf.RuleRef):
        if node.name == "NULL":
            return [(intent, ())]
        if node.name in VOCABULARY_RULES:
            return [(intent, ("{any}",))]
        if node.name not in rules:
            return []
        return _templates(rules[node.name], rules, intent, depth + 1)
    if isinstance(node, jsgf.Tagged):
        slot = None
        for tag in node.tags:
            key, _, value = tag.partition("=")
            if key.strip() == "intent" and value.strip() in INTENTS:
                intent = value.strip()
            elif key.strip() == "slot":
                slot = value.strip()
        if slot is not None and isinstance(node.item, jsgf.RuleRef) and (
                node.item.name in VOCABULARY_RULES):
            return [(intent, ("{" + slot + "}",))]
        return _templates(node.item, rules, intent, depth + 1)
    if isinstance(node, (jsgf.Optional_, jsgf.Repeat)):
        inner = _templates(node.item, rules, intent, depth + 1)
        optional = isinstance(node, jsgf.Optional_) or node.at_least == 0
        return ([(intent, ())] if optional else []) + inner
    if isinstance(node, jsgf.Alternatives):
        out = []
        for option in node.options:
            out.extend(_templates(option, rules, intent, depth + 1))
            if len(out) > MAX_TEMPLATES_PER_NODE:
                return out[:MAX_TEMPLATES_PER_NODE]
        return out
    combined: list[tuple[str | None, tuple[str, ...]]] = [(intent, ())]
    for item in node.items:
        following = []
        for got_intent, words in combined:
            for part_intent, part in _templates(item, rules, got_intent, depth + 1):
                following.append((part_intent if part_intent is not None else got_intent,
                                  words + part))
                if len(following) > MAX_TEMPLATES_PER_NODE:
                    break
        combined = following
    return combined


def _normalised(node: jsgf.Expansion) -> jsgf.Expansion:
    if isinstance(node, jsgf.Word):
        words = normalize_words(node.text)
        if len(words) == 1:
            return node if words[0] == node.text else jsgf.Word(words[0])
        return (jsgf.Sequence_(tuple(jsgf.Word(w) for w in words)) if words
                else jsgf.RuleRef("NULL"))
    if isinstance(node, jsgf.Sequence_):
        return jsgf.Sequence_(tuple(_normalised(i) for i in node.items))
    if isinstance(node, jsgf.Alternatives):
        return jsgf.Alternatives(tuple(_normalised(o) for o in node.options))
    if isinstance(node, (jsgf.Optional_, jsgf.Repeat, jsgf.Tagged)):
        return dataclasses.replace(node, item=_normalised(node.item))
    return node


def _choice(names: Sequence[str]) -> jsgf.Expansion:
    options = []
    for name in names:
        words = name.split()
        options.append(jsgf.Word(words[0]) if len(words) == 1 else
                       jsgf.Sequence_(tuple(jsgf.Word(w) for w in words)))
    return _choice_of(options)


def _choice_of(options: list[jsgf.Expansion]) -> jsgf.Expansion:
    if not options:
        return jsgf.RuleRef("VOID")
    return options[0] if len(options) == 1 else jsgf.Alternatives(tuple(options))


def _checked_name(name: str, kind: str) -> str:
    clean = grammar_name(name)
    if clean is None:
        raise GrammarError(f"{str(name)[:60]!r} cannot be an {kind} name of the grammar "
                           "(use letters, digits, ' and -)" if kind == "object" else
                           f"{str(name)[:60]!r} cannot be a relation name of the grammar "
                           "(use letters, digits, ' and -)")
    return clean


def _initial_words(source: jsgf.JsgfGrammar, rule_name: str) -> Iterator[str]:
    """Names written into the file's own <object>/<relation> rule, if it lists any."""
    rule = source.rules.get(rule_name)
    if rule is None:
        return
    for words in jsgf.expand(rule.expansion, {}):
        if words:
            yield " ".join(words)


def has_intent_tags(source: jsgf.JsgfGrammar) -> bool:
    return any(tag.partition("=")[0].strip() == "intent"
               for rule in source.rules.values()
               for node in jsgf.tagged_nodes(rule.expansion) for tag in node.tags)


def _check_tags(source: jsgf.JsgfGrammar) -> None:
    if not has_intent_tags(source):
        return          # a plain grammar (PocketSphinx's own, say): sentences are transcripts
    for rule in source.rules.values():
        for node in jsgf.tagged_nodes(rule.expansion):
            for tag in node.tags:
                key, eq, value = tag.partition("=")
                key, value = key.strip(), value.strip()
                if key == "intent" and eq and value in INTENTS:
                    continue
                if key == "slot" and eq and re.fullmatch(r"[a-z_]+", value):
                    continue
                if key == "intent":
                    raise GrammarError(f"{{{tag}}} names no known intent (known: "
                                       f"{', '.join(INTENTS)})", source.path, node.line)
                raise GrammarError(f"{{{tag}}} is not a tag kille-voice knows; write "
                                   "{intent=NAME} or {slot=NAME}", source.path, node.line)
    for rule in source.public_rules:
        if not _always_tagged(rule.expansion, source, {}):
            raise GrammarError(f"some sentences of <{rule.name}> carry no {{intent=NAME}} tag, "
                               "so they would mean nothing", source.path, rule.line)
    for rule_name in VOCABULARY_RULES:
        rule = source.rules.get(rule_name)
        if rule is not None:
            if any(ref.name not in jsgf.SPECIAL_RULES for ref in jsgf.references(rule.expansion)):
                raise GrammarError(f"<{rule_name}> may list names only (it is filled from "
                                   "the vocabulary files)", source.path, rule.line)


def _always_tagged(node: jsgf.Expansion, source: jsgf.JsgfGrammar,
                   memo: dict[str, bool]) -> bool:
    """Does every way through ``node`` pass an {intent=...} tag?"""
    if isinstance(node, jsgf.Tagged):
        return (any(t.partition("=")[0].strip() == "intent" for t in node.tags)
                or _always_tagged(node.item, source, memo))
    if isinstance(node, jsgf.RuleRef):
        rule = source.rules.get(node.name)
        if node.name == "VOID":
            return True                  # no way through at all
        if rule is None or node.name in VOCABULARY_RULES:
            return False
        if node.name not in memo:
            memo[node.name] = _always_tagged(rule.expansion, source, memo)
        return memo[node.name]
    if isinstance(node, jsgf.Sequence_):
        return any(_always_tagged(i, source, memo) for i in node.items)
    if isinstance(node, jsgf.Alternatives):
        return all(_always_tagged(o, source, memo) for o in node.options)
    if isinstance(node, jsgf.Repeat):
        return node.at_least > 0 and _always_tagged(node.item, source, memo)
    return False


def uses_rule(source: jsgf.JsgfGrammar, rule_name: str) -> bool:
    """Does the grammar define or refer to <rule_name>?"""
    return rule_name in source.rules or any(
        ref.name == rule_name for rule in source.rules.values()
        for ref in jsgf.references(rule.expansion))


def _import_loader(folder: Path):
    """Finds an imported grammar beside the importing file, as PocketSphinx does:
    <name>.jsgf or <name>.gram (for "com.acme.digits" also digits.jsgf / digits.gram)."""

    def load(grammar_name: str) -> tuple[str, str]:
        stems = dict.fromkeys([grammar_name, grammar_name.rpartition(".")[2]])
        tried = []
        for stem in stems:
            if not re.fullmatch(r"[\w.\-]+", stem) or stem.startswith("."):
                break
            for suffix in (".jsgf", ".gram"):
                candidate = folder / (stem + suffix)
                tried.append(candidate.name)
                if candidate.is_file():
                    return read_text(candidate), str(candidate)
        raise LookupError(f"the imported grammar {grammar_name[:60]} is not in {folder} "
                          f"(looked for {', '.join(tried) or 'a file of that name'})")

    return load


# Bounds on the decoder's finite-state graph, checked when a grammar file is loaded (names
# taught later grow it further; see the report of issue 16). Measured with
# tests/test_grammar_bounds.py on a 1 s WAV with the bundled model, on a 2-core machine
# shared with 7 other jobs (load 12): one group of 1,000 words decoded in 0.4-0.7 s; two
# groups of 141 words in a row (19,881 word pairs) in 2.5 s, so pairs are kept to a tenth of
# that; kille.jsgf with objects.txt has 566 words and 995 pairs (0.8 s). 2,000 copies of one
# word took 114 s before identical alternatives were merged (issue 16).
MAX_DECODER_WORDS = 1_000
MAX_WORD_PAIRS = 2_000
MAX_ALTERNATIVES = 1_000
# Taught names are alternatives of <object> that no bound above sees (they come after the
# file is loaded, one per lesson), so the recogniser's grammar holds at most this many of
# them, the most recently taught (names_to_listen_for; the grammar's own names come on top).
# The knowledge store keeps every name: the others are still recognised by sight and
# understood when typed (issue 14 asks for 1,000 objects). Measured with `kille-voice
# bench vocabulary --repeats 3 --clips 3 [--skip 3|6]`: kille.jsgf with its 13 names plus N
# dictionary words, PocketSphinx with the bundled model, clean 1.5-3.3 s clips of
# audio_fixtures/voices/ (3 in-grammar, 3 off-grammar per set), 2 cores at load 2-4.5.
# Worst clip's CPU real-time factor, set A (first clips) / set B (--skip 3): 0.25/0.21 at 0
# names, 0.27/0.48 at 100, 0.39/0.68 at 200, -/1.05 at 300, 0.98/1.40 at 400, 3.3/- at
# 1,000; opening the decoder (after every lesson) took 0.4-0.7 s up to 200, 1.7-2.7 s at 400.
# Rule: the largest N whose worst clip stays under 0.5 of real time on A and B, so a machine
# twice as busy still answers in time: 100 (200 passed on A alone; B showed 0.68). Scored
# on set C (--skip 6, not used to choose): worst 0.55 CPU / 0.56 wall at 100 names, under
# real time though a little over the 0.5 aimed at (0.63 / 0.84 at 200), load 2.2. No bound
# keeps a 2-core machine at load 16 in real time (issue 16 measured 100 names at 5.3 s on
# a 1.1 s clip there).
MAX_TAUGHT_NAMES = 100


class Listening(NamedTuple):
    """Which taught names a recogniser's grammar holds (``heard``, sorted, so the grammar
    changes only when the set does) and which it leaves out (``unheard``, newest first),
    both spelled as grammar words."""

    heard: tuple[str, ...]
    unheard: tuple[str, ...]


def names_to_listen_for(taught_newest_first: Iterable[str], own_names: Iterable[str] = (),
                        most: int = MAX_TAUGHT_NAMES) -> Listening:
    """The taught names a recogniser listens for: the ``most`` most recently taught
    (``KnowledgeStore.names_newest_first``), so a name just taught is always heard.

    ``own_names``, the names the grammar starts with (objects.txt), are heard anyway and
    take no place; neither does a name that cannot be a grammar word (``grammar_name``), a
    repeat, or a spelling of one of these.
    """
    if isinstance(most, bool) or not isinstance(most, int) or most < 0:
        raise ValueError("most must be a whole number, 0 or more")
    own = set(filter(None, map(grammar_name, own_names)))
    taught = [n for n in dict.fromkeys(map(grammar_name, taught_newest_first))
              if n is not None and n not in own]
    return Listening(tuple(sorted(taught[:most])), tuple(taught[most:]))


def _check_size(source: jsgf.JsgfGrammar, rules: dict, top: jsgf.Expansion) -> None:
    for name, expansion in rules.items():
        if name in VOCABULARY_RULES:
            continue
        wide = jsgf.widest(expansion)
        if wide > MAX_ALTERNATIVES:
            rule = source.rules[name]
            raise GrammarError(f"<{name}> has a group of {wide:,} alternatives, more than "
                               f"the {MAX_ALTERNATIVES:,} the recogniser can search in real "
                               "time", source.path, rule.line)
    size = jsgf.decoder_size(top, rules)
    pairs = jsgf.word_pairs(top, rules) if size <= MAX_DECODER_WORDS else 0
    if size > MAX_DECODER_WORDS or pairs > MAX_WORD_PAIRS:
        memo: dict = {}
        own = [n for n in source.rules if n not in VOCABULARY_RULES]
        biggest = max(own, key=lambda n: jsgf.decoder_size(rules[n], rules, memo))
        what = (f"{size:,} words (more than {MAX_DECODER_WORDS:,})"
                if size > MAX_DECODER_WORDS else
                f"{pairs:,} word-to-word transitions (more than {MAX_WORD_PAIRS:,})")
        raise GrammarError(f"the grammar expands to {what} for the recogniser, which it "
                           f"cannot search in real time; the largest rule is <{biggest}>",
                           source.path, source.rules[biggest].line)


def _beside(grammar_path: Path, explicit: str | Path | None, filename: str) -> Path | None:
    if explicit is not None:
        return Path(explicit)
    for candidate in (grammar_path.parent / filename, config.grammars_dir() / filename):
        if candidate.is_file():
            return candidate
    return None


def read_objects(path: str | Path) -> list[str]:
    """Object names, one a line; blank lines and lines starting with # are skipped."""
    path = Path(path)
    names = []
    for number, line in enumerate(read_text(path).splitlines(), start=1):
        line = line.strip()
        if not line or line.startswith("#"):
            continue
        clean = grammar_name(line)
        if clean is None:
            raise GrammarError(f"{line[:60]!r} cannot be an object name (use letters, digits, "
                               "' and -)", str(path), number)
        names.append(clean)
    return names


def read_relations(path: str | Path) -> list[str]:
    """Relation names from relations.tsv, both columns, in file order (see ``relations``)."""
    return [name for pair in read_relation_pairs(path) for name in pair]
