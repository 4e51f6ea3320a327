"""A small JSGF reader: grammar text in, rules of expansions out, errors with file and line.

Only what a finite command grammar needs: words, quoted words, ``<rule>`` references,
``( )`` groups, ``[ ]`` options, ``|`` alternatives (``/weight/`` accepted and ignored),
``*`` / ``+`` repeats, ``{tag}`` tags and ``import <grammar.rule>;`` / ``import
<grammar.*>;`` of grammar files in the same folder (the caller's loader finds them).
Recursive rules are refused with a clear error, because both engines and the parser need
every sentence to be enumerable.

Three pure functions work on the parsed rules: ``expand`` (every sentence), ``parses``
(every way a word sequence fits a rule, with the tags it passed through) and ``render``
(JSGF text again, for PocketSphinx).
"""

from __future__ import annotations

import itertools
import re
from dataclasses import dataclass, field, replace
from typing import Callable, Iterator, Mapping, Sequence, Union

from kille_voice.errors import GrammarError

SPECIAL_RULES = ("NULL", "VOID")     # JSGF's empty sentence and impossible sentence
# Limits that keep every walk over the rules well inside Python's stack.
MAX_NESTING = 40          # ( [ groups inside each other
MAX_POSTFIX = 8           # * + {tag} after one unit
MAX_DEPTH = 100           # rules referring to rules, groups included


@dataclass(frozen=True)
class Word:
    text: str


@dataclass(frozen=True)
class RuleRef:
    name: str
    line: int = field(default=0, compare=False)


@dataclass(frozen=True)
class Sequence_:
    items: tuple["Expansion", ...]


@dataclass(frozen=True)
class Alternatives:
    options: tuple["Expansion", ...]


@dataclass(frozen=True)
class Optional_:
    item: "Expansion"


@dataclass(frozen=True)
class Repeat:
    item: "Expansion"
    at_least: int          # 0 for ``*``, 1 for ``+``


@dataclass(frozen=True)
class Tagged:
    item: "Expansion"
    tags: tuple[str, ...]
    line: int = field(default=0, compare=False)


Expansion = Union[Word, RuleRef, Sequence_, Alternatives, Optional_, Repeat, Tagged]


@dataclass(frozen=True)
class Rule:
    name: str
    expansion: Expansion
    public: bool = False
    line: int = 0


@dataclass(frozen=True)
class JsgfGrammar:
    """The rules of one grammar file, in file order."""

    name: str
    rules: Mapping[str, Rule]
    path: str | None = None
    imported: frozenset[str] = frozenset()     # rules that came in by import (renamed)

    @property
    def public_rules(self) -> tuple[Rule, ...]:
        return tuple(r for r in self.rules.values() if r.public)


# --- reading -------------------------------------------------------------------------

@dataclass(frozen=True)
class _Tok:
    kind: str      # word | quoted | ref | tag | weight | punct | header
    text: str
    line: int


_PUNCT = set(";=|()[]*+")
_WORD_STOP = set(";=|()[]*+<>{}\"/") | set(" \t\r\n\f\v")
_RULE_NAME = re.compile(r"^[^\s<>;=|*+()\[\]{}\"/]+$")


def _tokens(text: str, path: str | None) -> list[_Tok]:
    out: list[_Tok] = []
    i, line, n = 0, 1, len(text)
    if text.startswith("\ufeff"):
        i = 1
    while i < n:
        c = text[i]
        if c == "\n":
            line += 1
            i += 1
        elif c.isspace():
            i += 1
        elif text.startswith("//", i):
            j = text.find("\n", i)
            i = n if j < 0 else j
        elif text.startswith("/*", i):
            j = text.find("*/", i + 2)
            if j < 0:
                raise GrammarError("a /* comment is never closed with */", path, line)
            line += text.count("\n", i, j)
            i = j + 2
        elif c == "#" and not out:
            j = text.find(";", i)
            if j < 0:
                raise GrammarError("the #JSGF header does not end with ';'", path, line)
            out.append(_Tok("header", text[i:j], line))
            line += text.count("\n", i, j)
            out.append(_Tok("punct", ";", line))
            i = j + 1
        elif c in "<{/\"":
            close = {"<": ">", "{": "}", "/": "/", "\"": "\""}[c]
            j, start_line = i + 1, line
            buf = []
            while j < n and text[j] != close:
                if text[j] == "\\" and c in "{\"" and j + 1 < n:
                    j += 1
                if text[j] == "\n":
                    if c in "</":
                        break
                    line += 1
                buf.append(text[j])
                j += 1
            if j >= n or text[j] != close:
                what = {"<": "a rule name <...", "{": "a tag {...", "/": "a weight /...",
                        "\"": "a quoted word \"..."}[c]
                raise GrammarError(f"{what} is never closed with {close}", path, start_line)
            kind = {"<": "ref", "{": "tag", "/": "weight", "\"": "quoted"}[c]
            out.append(_Tok(kind, "".join(buf), start_line))
            i = j + 1
        elif c in _PUNCT:
            out.append(_Tok("punct", c, line))
            i += 1
        elif c in "<>{}":
            raise GrammarError(f"unexpected '{c}'", path, line)
        else:
            j = i
            while j < n and text[j] not in _WORD_STOP:
                j += 1
            out.append(_Tok("word", text[i:j], line))
            i = j
    return out


class _Reader:
    """Recursive descent over the tokens of one ``... ;`` statement."""

    def __init__(self, toks: Sequence[_Tok], path: str | None, end_line: int):
        self.toks, self.i, self.path, self.end_line = toks, 0, path, end_line
        self.nesting = 0

    def peek(self) -> _Tok | None:
        return self.toks[self.i] if self.i < len(self.toks) else None

    def error(self, message: str) -> GrammarError:
        tok = self.peek()
        return GrammarError(message, self.path, tok.line if tok else self.end_line)

    def is_punct(self, chars: str) -> bool:
        tok = self.peek()
        return tok is not None and tok.kind == "punct" and tok.text in chars

    def alternatives(self) -> Expansion:
        options = [self.weighted_sequence()]
        while self.is_punct("|"):
            self.i += 1
            options.append(self.weighted_sequence())
        return options[0] if len(options) == 1 else Alternatives(tuple(options))

    def weighted_sequence(self) -> Expansion:
        tok = self.peek()
        if tok is not None and tok.kind == "weight":
            try:
                float(tok.text)
            except ValueError:
                raise self.error(f"weight /{tok.text}/ is not a number") from None
            self.i += 1
        items = []
        while True:
            unit = self.unit()
            if unit is None:
                break
            items.append(unit)
        if not items:
            tok = self.peek()
            found = "the end of the rule" if tok is None else repr(tok.text)
            raise self.error(f"expected a word, <rule>, ( or [ but found {found}")
        return items[0] if len(items) == 1 else Sequence_(tuple(items))

    def unit(self) -> Expansion | None:
        tok = self.peek()
        if tok is None:
            return None
        if tok.kind == "word":
            self.i += 1
            item: Expansion = Word(tok.text.casefold())
        elif tok.kind == "quoted":
            self.i += 1
            words = tok.text.casefold().split()
            if not words:
                raise GrammarError("an empty quoted word \"\"", self.path, tok.line)
            item = Word(words[0]) if len(words) == 1 else Sequence_(tuple(Word(w) for w in words))
        elif tok.kind == "ref":
            name = tok.text.strip()
            if not _RULE_NAME.match(name):
                raise GrammarError(f"<{tok.text}> is not a valid rule name", self.path, tok.line)
            self.i += 1
            item = RuleRef(name, tok.line)
        elif tok.kind == "punct" and tok.text in "([":
            self.nesting += 1
            if self.nesting > MAX_NESTING:
                raise self.error(f"groups are nested more than {MAX_NESTING} deep")
            self.i += 1
            inner = self.alternatives()
            self.nesting -= 1
            close = ")" if tok.text == "(" else "]"
            if not self.is_punct(close):
                raise self.error(f"the '{tok.text}' opened on line {tok.line} is not closed "
                                 f"with '{close}'")
            self.i += 1
            item = inner if tok.text == "(" else Optional_(inner)
        elif tok.kind == "tag":
            raise self.error("a {tag} must follow a word, <rule> or group")
        else:
            return None
        postfix = 0
        while True:
            tok = self.peek()
            if tok is not None and (tok.kind == "tag" or (tok.kind == "punct"
                                                          and tok.text in "*+")):
                postfix += 1
                if postfix > MAX_POSTFIX:
                    raise self.error(f"more than {MAX_POSTFIX} '*', '+' or tags after one word")
            if tok is not None and tok.kind == "punct" and tok.text in "*+":
                self.i += 1
                at_least = 0 if tok.text == "*" else 1
                if isinstance(item, Repeat):          # a** is a*, (a+)* is a*
                    item = Repeat(item.item, min(item.at_least, at_least))
                else:
                    item = Repeat(item, at_least)
            elif tok is not None and tok.kind == "tag":
                tags = []
                while (tok := self.peek()) is not None and tok.kind == "tag":
                    tags.append(tok.text.strip())
                    self.i += 1
                item = Tagged(item, tuple(tags), tok.line if tok else self.end_line)
            else:
                return item


def _statements(toks: list[_Tok]) -> Iterator[tuple[list[_Tok], int]]:
    current: list[_Tok] = []
    for tok in toks:
        if tok.kind == "punct" and tok.text == ";":
            yield current, tok.line
            current = []
        else:
            current.append(tok)
    if current:
        raise GrammarError("the last statement does not end with ';'", None, current[0].line)


def parse_jsgf(text: str, path: str | None = None, provided: Sequence[str] = (),
               loader: Callable[[str], tuple[str, str]] | None = None,
               _seen: tuple[str, ...] = (),
               _parsed: dict | None = None) -> JsgfGrammar:
    """Read JSGF text. ``provided`` names rules the caller fills in (vocabulary), so a
    reference to them is not an error even when the file does not define them.

    ``loader(grammar_name)`` returns (text, path) of an imported grammar; its rules come in
    renamed ``grammar__rule`` (so one file can be written for PocketSphinx), its public
    rules also under their own and their qualified name, as JSGF's import says."""
    toks = _tokens(text, path)
    name = None
    rules: dict[str, Rule] = {}
    imports: list[tuple[str, int]] = []
    try:
        statements = list(_statements(toks))
    except GrammarError as exc:
        raise GrammarError(str(exc), path, exc.line) from None
    for stmt, end_line in statements:
        if not stmt:
            raise GrammarError("an empty statement (a ';' on its own)", path, end_line)
        head = stmt[0]
        if head.kind == "header":
            # PocketSphinx reads "#JSGF v1.0;" too (its own test grammars use it).
            if not re.match(r"^#JSGF\s+V1\.0(\s+\S+){0,2}\s*$", head.text, re.IGNORECASE):
                raise GrammarError("the header must read '#JSGF V1.0;'", path, head.line)
            continue
        if head.kind == "word" and head.text == "grammar":
            if len(stmt) != 2 or stmt[1].kind != "word":
                raise GrammarError("write the grammar name as 'grammar NAME;'", path, head.line)
            name = stmt[1].text
            continue
        if head.kind == "word" and head.text == "import":
            if len(stmt) != 2 or stmt[1].kind != "ref" or "." not in stmt[1].text.strip():
                raise GrammarError("write an import as 'import <grammar.rule>;' or "
                                   "'import <grammar.*>;'", path, head.line)
            imports.append((stmt[1].text.strip(), head.line))
            continue
        public = head.kind == "word" and head.text == "public"
        rest = stmt[1:] if public else stmt
        if (len(rest) < 2 or rest[0].kind != "ref" or rest[1].kind != "punct"
                or rest[1].text != "="):
            raise GrammarError("expected a rule: '<name> = words ;' (or 'public <name> = ...;')",
                               path, head.line)
        rule_name = rest[0].text.strip()
        if not _RULE_NAME.match(rule_name) or rule_name in SPECIAL_RULES:
            raise GrammarError(f"<{rule_name}> cannot be defined as a rule", path, rest[0].line)
        if rule_name in rules:
            raise GrammarError(f"rule <{rule_name}> is defined twice (first on line "
                               f"{rules[rule_name].line})", path, rest[0].line)
        reader = _Reader(rest[2:], path, end_line)
        expansion = reader.alternatives()
        if reader.peek() is not None:
            tok = reader.peek()
            raise GrammarError(f"unexpected {tok.text!r}; is a '|', ')' or ']' missing?",
                               path, tok.line)
        rules[rule_name] = Rule(rule_name, expansion, public, rest[0].line)
    own_names = set(rules)
    if imports:
        if loader is None:
            raise GrammarError("this grammar imports other grammars, which are looked for "
                               "beside its file; load it from a file", path, imports[0][1])
        rules = _with_imports(rules, imports, path, loader, _seen + ((name or "grammar"),),
                              {} if _parsed is None else _parsed)
    if not any(r.public for r in rules.values()):
        raise GrammarError("the grammar has no public rule (write 'public <name> = ...;')",
                           path, toks[-1].line if toks else 1)
    grammar = JsgfGrammar(name or "grammar", rules, path,
                          frozenset(n for n in rules if n not in own_names))
    try:
        check_references(grammar, provided)
        deepest = max(depth(RuleRef(r.name), grammar.rules, {}) for r in grammar.public_rules)
    except RecursionError:
        deepest = MAX_DEPTH + 1
    if deepest > MAX_DEPTH:
        raise GrammarError(f"rules and groups are nested more than {MAX_DEPTH} deep",
                           path, grammar.public_rules[0].line)
    return grammar


MAX_IMPORTED_GRAMMARS = 32
_MANGLE = "__"


def _with_imports(rules: dict[str, Rule], imports: list[tuple[str, int]], path: str | None,
                  loader: Callable[[str], tuple[str, str]], seen: tuple[str, ...],
                  parsed: dict) -> dict[str, Rule]:
    """The file's rules plus the rules its imports name, references resolved.

    ``parsed`` holds every grammar read so far in this load, so a grammar imported by many
    others is read once (files that each import all the earlier ones would otherwise be
    read 2^n times)."""
    merged = dict(rules)
    visible: dict[str, str] = {}          # a name this file may use -> the merged rule name
    for target, line in imports:
        grammar_name, _, rule_name = target.rpartition(".")
        if grammar_name in seen:
            raise GrammarError(f"grammars import each other in a circle "
                               f"({' -> '.join(seen + (grammar_name,))})", path, line)
        loading = parsed.setdefault(None, [])      # every grammar started in this load
        other = parsed.get(grammar_name)
        if other is None:
            if len(loading) >= MAX_IMPORTED_GRAMMARS:
                raise GrammarError(f"more than {MAX_IMPORTED_GRAMMARS} grammars are imported",
                                   path, line)
            loading.append(grammar_name)
            try:
                text, other_path = loader(grammar_name)
            except LookupError as exc:                # the file is not there: say where from
                raise GrammarError(str(exc.args[0]), path, line) from None
            other = parse_jsgf(text, other_path, loader=loader, _seen=seen, _parsed=parsed)
            parsed[grammar_name] = other
        other_path = other.path
        prefix = grammar_name.rpartition(".")[2] + _MANGLE
        # Its own rules get its name in front; what it imported itself keeps the name it
        # was given then, so a grammar imported along several ways is one copy.
        renames = {n: n if n in other.imported else prefix + n for n in other.rules}
        for other_name, rule in other.rules.items():
            new_name = renames[other_name]
            if new_name in merged:
                continue                  # imported twice
            merged[new_name] = Rule(new_name, _renamed(rule.expansion, renames), False,
                                    rule.line)
        wanted = [r for r in other.rules.values() if r.public and (
            rule_name == "*" or r.name == rule_name)]
        if not wanted:
            raise GrammarError(f"<{target}> names no public rule of grammar {grammar_name} "
                               f"({other_path})", path, line)
        for rule in wanted:
            visible.setdefault(rule.name, renames[rule.name])
            visible[f"{grammar_name}.{rule.name}"] = renames[rule.name]
    own = {n: n for n in rules}
    for name, rule in rules.items():
        merged[name] = Rule(name, _renamed(rule.expansion, {**visible, **own}), rule.public,
                            rule.line)
    return merged


def _renamed(node: Expansion, names: Mapping[str, str]) -> Expansion:
    if isinstance(node, RuleRef):
        return RuleRef(names.get(node.name, node.name), node.line)
    if isinstance(node, Sequence_):
        return Sequence_(tuple(_renamed(i, names) for i in node.items))
    if isinstance(node, Alternatives):
        return Alternatives(tuple(_renamed(o, names) for o in node.options))
    if isinstance(node, (Optional_, Repeat, Tagged)):
        return replace(node, item=_renamed(node.item, names))
    return node


def deduplicated(node: Expansion) -> Expansion:
    """The same expansion with identical alternatives written once ("a | a | b" is "a | b"):
    PocketSphinx builds a path for each copy, and 2,000 copies of one word took 114 s to
    decode a second of speech (issue 16)."""
    if isinstance(node, Sequence_):
        return Sequence_(tuple(deduplicated(i) for i in node.items))
    if isinstance(node, Alternatives):
        options = tuple(dict.fromkeys(deduplicated(o) for o in node.options))
        return options[0] if len(options) == 1 else Alternatives(options)
    if isinstance(node, (Optional_, Repeat, Tagged)):
        return replace(node, item=deduplicated(node.item))
    return node


def decoder_size(node: Expansion, rules: RuleTable, memo: dict[str, int] | None = None) -> int:
    """Word arcs of the finite-state graph PocketSphinx builds: every rule reference is a
    copy of the rule, so this is the word count with references written out."""
    memo = {} if memo is None else memo
    if isinstance(node, Word):
        return 1
    if isinstance(node, RuleRef):
        if node.name not in rules:
            return 0
        if node.name not in memo:
            memo[node.name] = 0               # no loops (check_references refuses them)
            memo[node.name] = decoder_size(rules[node.name], rules, memo)
        return memo[node.name]
    if isinstance(node, (Sequence_, Alternatives)):
        children = node.items if isinstance(node, Sequence_) else node.options
        return sum(decoder_size(c, rules, memo) for c in children)
    return 1 + decoder_size(node.item, rules, memo)


def word_pairs(node: Expansion, rules: RuleTable) -> int:
    """How many (word, next word) transitions the decoder's graph has: at each point where
    one word may end and another begin, the product of the two counts. Decoding time
    follows this (two groups of 141 words in a row, 20,000 pairs, took 2.5 s for a second
    of speech on a busy machine; one group of 1,000 words, no pairs, 0.4 s)."""
    memo: dict[str, tuple[int, int, bool, int]] = {}

    def walk(n: Expansion) -> tuple[int, int, bool, int]:
        """(words that can start it, words that can end it, may it be empty, pairs)."""
        if isinstance(n, Word):
            return 1, 1, False, 0
        if isinstance(n, RuleRef):
            if n.name == "NULL":
                return 0, 0, True, 0
            if n.name not in rules:
                return 0, 0, False, 0
            if n.name not in memo:
                memo[n.name] = (0, 0, True, 0)          # no loops (refused earlier)
                memo[n.name] = walk(rules[n.name])
            return memo[n.name]
        if isinstance(n, Tagged):
            return walk(n.item)
        if isinstance(n, (Optional_, Repeat)):
            first, last, empty, pairs = walk(n.item)
            if isinstance(n, Repeat):
                pairs += last * first
            return first, last, empty or isinstance(n, Optional_) or n.at_least == 0, pairs
        if isinstance(n, Alternatives):
            parts = [walk(o) for o in n.options]
            return (sum(p[0] for p in parts), sum(p[1] for p in parts),
                    any(p[2] for p in parts), sum(p[3] for p in parts))
        first = last = pairs = 0
        empty = True
        for item in n.items:
            f, l, e, p = walk(item)
            pairs += p + last * f
            if empty:
                first += f
            last = l + (last if e else 0)
            empty = empty and e
        return first, last, empty, pairs

    return walk(node)[3]


def widest(node: Expansion) -> int:
    """The most alternatives one group of ``node`` has (rule references not followed)."""
    if isinstance(node, Alternatives):
        return max(len(node.options), max(widest(o) for o in node.options))
    if isinstance(node, Sequence_):
        return max(widest(i) for i in node.items)
    if isinstance(node, (Optional_, Repeat, Tagged)):
        return widest(node.item)
    return 1


def depth(node: Expansion, rules: Mapping[str, Rule], memo: dict[str, int]) -> int:
    """How deep walks over ``node`` go (rule references followed)."""
    if isinstance(node, Word):
        return 1
    if isinstance(node, RuleRef):
        if node.name not in rules:
            return 1
        if node.name not in memo:
            memo[node.name] = 1 + depth(rules[node.name].expansion, rules, memo)
        return memo[node.name]
    if isinstance(node, (Sequence_, Alternatives)):
        children = node.items if isinstance(node, Sequence_) else node.options
        return 1 + max(depth(c, rules, memo) for c in children)
    return 1 + depth(node.item, rules, memo)


def nodes(node: Expansion) -> Iterator[Expansion]:
    """``node`` and every expansion inside it, parents before children, left to right
    (rule references are not followed)."""
    yield node
    if isinstance(node, (Sequence_, Alternatives)):
        for child in (node.items if isinstance(node, Sequence_) else node.options):
            yield from nodes(child)
    elif isinstance(node, (Optional_, Repeat, Tagged)):
        yield from nodes(node.item)


def references(node: Expansion) -> Iterator[RuleRef]:
    return (n for n in nodes(node) if isinstance(n, RuleRef))


def tagged_nodes(node: Expansion) -> Iterator[Tagged]:
    return (n for n in nodes(node) if isinstance(n, Tagged))


def check_references(grammar: JsgfGrammar, provided: Sequence[str] = ()) -> None:
    """Every reference names a rule, and no rule reaches itself (grammars stay finite)."""
    known = set(grammar.rules) | set(SPECIAL_RULES) | set(provided)
    for rule in grammar.rules.values():
        for ref in references(rule.expansion):
            if ref.name not in known:
                raise GrammarError(f"rule <{ref.name}> is used but never defined",
                                   grammar.path, ref.line or rule.line)
    state: dict[str, int] = {}        # 1 = being visited, 2 = done

    def visit(name: str, trail: tuple[str, ...]) -> None:
        rule = grammar.rules.get(name)
        if rule is None or state.get(name) == 2:
            return
        if state.get(name) == 1:
            loop = " -> ".join(f"<{n}>" for n in trail[trail.index(name):] + (name,))
            first = grammar.rules[trail[trail.index(name)]]
            raise GrammarError(f"rules refer to themselves ({loop}); the grammar must be finite",
                               grammar.path, first.line)
        state[name] = 1
        for ref in references(rule.expansion):
            visit(ref.name, trail + (name,))
        state[name] = 2

    for rule_name in grammar.rules:
        visit(rule_name, ())


# --- using ---------------------------------------------------------------------------

RuleTable = Mapping[str, Expansion]


def expand(node: Expansion, rules: RuleTable) -> Iterator[tuple[str, ...]]:
    """Every word sequence of ``node``; a repeat contributes zero (``*``) or one copy."""
    if isinstance(node, Word):
        yield (node.text,)
    elif isinstance(node, RuleRef):
        if node.name == "NULL":
            yield ()
        elif node.name != "VOID":
            yield from expand(rules[node.name], rules)
    elif isinstance(node, Tagged):
        yield from expand(node.item, rules)
    elif isinstance(node, Optional_):
        yield ()
        yield from expand(node.item, rules)
    elif isinstance(node, Repeat):
        if node.at_least == 0:
            yield ()
        yield from expand(node.item, rules)
    elif isinstance(node, Alternatives):
        for option in node.options:
            yield from expand(option, rules)
    elif isinstance(node, Sequence_):
        yield from _expand_sequence(node.items, rules)


def _expand_sequence(items: Sequence[Expansion], rules: RuleTable) -> Iterator[tuple[str, ...]]:
    parts = []
    for item in items:
        options = list(expand(item, rules))
        if not options:
            return
        parts.append(options)
    for combination in itertools.product(*parts):
        yield tuple(word for part in combination for word in part)


def words_of(node: Expansion, rules: RuleTable) -> set[str]:
    """Every word that can occur, without expanding the sentences."""
    out: set[str] = set()
    seen: set[str] = set()
    pending = [node]
    while pending:
        for n in nodes(pending.pop()):
            if isinstance(n, Word):
                out.add(n.text)
            elif isinstance(n, RuleRef) and n.name in rules and n.name not in seen:
                seen.add(n.name)
                pending.append(rules[n.name])
    return out


def longest(node: Expansion, rules: RuleTable) -> float:
    """The most words a sentence of ``node`` can have (inf with repeats)."""
    if isinstance(node, Word):
        return 1
    if isinstance(node, RuleRef):
        return longest(rules[node.name], rules) if node.name in rules else 0
    if isinstance(node, Sequence_):
        return sum(longest(i, rules) for i in node.items)
    if isinstance(node, Alternatives):
        return max(longest(o, rules) for o in node.options)
    if isinstance(node, Repeat):
        return float("inf")
    return longest(node.item, rules)


# One tag passed on the way, with the span of words it covers: (tag, start, end).
Capture = tuple[str, int, int]
# Ends ``parses``' input as "and then at least one more word, whatever follows":
# ``words + [MORE_WORDS]`` parses to its end exactly when some sentence starts with
# ``words`` and goes on (``Grammar.continues``).
MORE_WORDS = "\x00more words"


def parses(node: Expansion, rules: RuleTable, words: Sequence[str],
           pos: int = 0) -> Iterator[tuple[int, tuple[Capture, ...]]]:
    """Every (end position, captured tags) for which ``words[pos:end]`` fits ``node``."""
    if isinstance(node, Word):
        if pos < len(words) and (words[pos] == node.text or words[pos] is MORE_WORDS):
            yield pos + 1, ()
        elif pos == len(words) and pos and words[-1] is MORE_WORDS:
            yield pos, ()            # past MORE_WORDS, the sentence's rest fits anything
    elif isinstance(node, RuleRef):
        if node.name == "NULL":
            yield pos, ()
        elif node.name != "VOID":
            yield from parses(rules[node.name], rules, words, pos)
    elif isinstance(node, Tagged):
        for end, caps in parses(node.item, rules, words, pos):
            yield end, caps + tuple((tag, pos, end) for tag in node.tags)
    elif isinstance(node, Optional_):
        yield pos, ()
        yield from parses(node.item, rules, words, pos)
    elif isinstance(node, Alternatives):
        for option in node.options:
            yield from parses(option, rules, words, pos)
    elif isinstance(node, Sequence_):
        yield from _parse_sequence(node.items, rules, words, pos)
    elif isinstance(node, Repeat):
        yield from _parse_repeat(node, rules, words, pos, 0)


def _parse_sequence(items, rules, words, pos):
    """Depth-first over the items with an explicit stack (long sequences stay flat)."""
    if not items:
        yield pos, ()
        return
    iterators = [parses(items[0], rules, words, pos)]
    before = [()]                # captures gathered before item k
    while iterators:
        try:
            end, caps = next(iterators[-1])
        except StopIteration:
            iterators.pop()
            before.pop()
            continue
        gathered = before[-1] + caps
        if len(iterators) == len(items):
            yield end, gathered
        else:
            iterators.append(parses(items[len(iterators)], rules, words, end))
            before.append(gathered)


def _parse_repeat(node: Repeat, rules, words, pos, count):
    if count >= node.at_least:
        yield pos, ()
    for mid, caps in parses(node.item, rules, words, pos):
        if mid == pos:        # an empty repetition would loop for ever
            continue
        for end, more in _parse_repeat(node, rules, words, mid, count + 1):
            yield end, caps + more


def render(node: Expansion, top: bool = True) -> str:
    """JSGF text of an expansion (groups parenthesised only where needed)."""
    if isinstance(node, Word):
        return node.text if not (_WORD_STOP & set(node.text)) else '"' + node.text + '"'
    if isinstance(node, RuleRef):
        return f"<{node.name}>"
    if isinstance(node, Tagged):
        inner = render(node.item, top=False)
        if isinstance(node.item, (Sequence_, Alternatives)):
            inner = f"({inner})"
        tags = " ".join("{" + t.replace("}", "\\}") + "}" for t in node.tags)
        return f"{inner} {tags}"
    if isinstance(node, Optional_):
        return f"[{render(node.item)}]"
    if isinstance(node, Repeat):
        inner = render(node.item, top=False)
        if isinstance(node.item, (Sequence_, Alternatives, Tagged)):
            inner = f"({inner})"
        return inner + ("*" if node.at_least == 0 else "+")
    if isinstance(node, Sequence_):
        parts = []
        for item in node.items:
            parts.append(render(item, top=False))
        return " ".join(parts)
    text = " | ".join(render(o) for o in node.options)
    return text if top else f"({text})"

