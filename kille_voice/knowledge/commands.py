"""``kille-voice knowledge list|forget|rename|merge|export|import``: the store from the shell."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from kille_voice.config import default_db_path
from kille_voice.knowledge.bundle import _check_destination, add_bundle, export_bundle, read_bundle
from kille_voice.knowledge.store import KnowledgeStore, normalize_name
from kille_voice.language.grammar import Grammar, names_to_listen_for
from kille_voice.language.names import grammar_name, terminal_text


def register(groups) -> None:
    knowledge = groups.root.add_parser("knowledge", help="list and edit what the agent knows")
    sub = knowledge.add_subparsers(dest="knowledge_command", metavar="ACTION")
    knowledge.set_defaults(func=lambda args: knowledge.print_help() or 2)

    def add(name: str, help_text: str, handler) -> argparse.ArgumentParser:
        p = sub.add_parser(name, help=help_text)
        p.add_argument("--db", help="knowledge database (default: KILLE_DB or the data folder)")
        p.set_defaults(func=handler)
        return p

    p = add("list", "objects and relations with their sample counts", _list)
    p.add_argument("--json", action="store_true", help="print JSON")
    p = add("forget", "forget an object with all its samples and relation samples", _forget)
    p.add_argument("name", nargs="+", metavar="NAME")
    p = add("rename", "give an object a new name", _rename)
    p.add_argument("old", metavar="OLD")
    p.add_argument("new", metavar="NEW")
    p = add("merge", "fold SOURCE's samples into TARGET and forget SOURCE", _merge)
    p.add_argument("source", metavar="SOURCE")
    p.add_argument("target", metavar="TARGET")
    p = add("export", "write everything known to a portable file", _export)
    p.add_argument("file", metavar="FILE")
    p.add_argument("--force", action="store_true", help="replace FILE if it exists")
    p.add_argument("--json", action="store_true", help="print JSON")
    p = add("import", "add the knowledge in an exported file (all of it or none)", _import)
    p.add_argument("file", metavar="FILE")
    p.add_argument("--json", action="store_true", help="print JSON")


def _open(args, create: bool = False):
    return KnowledgeStore(default_db_path(args.db), create=create)


def _list(args) -> int:
    path = default_db_path(args.db)
    objects: list = []
    relations: list = []
    if path.exists():  # listing must not create a database as a side effect
        with KnowledgeStore(path) as store:
            heard = _heard_by_voice(store)
            objects = [{"name": o.name, "samples": o.samples,
                        "heard_by_voice": grammar_name(o.name) in heard}
                       for o in store.objects()]
            relations = [{"relation": r, "samples": n} for r, n in store.relations()]
    if args.json:
        # json.dumps escapes every control character (ensure_ascii), so this is safe to print.
        print(json.dumps({"db": str(path), "objects": objects, "relations": relations},
                         indent=2))
        return 0
    # A database written by an older version (or by hand) may hold names with controls:
    # they are shown escaped, never sent to the terminal raw.
    if not objects:
        print(f"I don't know any objects yet ({_shown(path)}).")
    else:
        print(f"Objects ({len(objects)}):")
        for o in objects:
            typed_only = "" if o["heard_by_voice"] else " (understood when typed, not spoken)"
            print(f"  {_shown(o['name'])}: {_count(o['samples'], 'sample')}{typed_only}")
    if relations:
        print(f"Relations ({len(relations)}):")
        for r in relations:
            print(f"  {_shown(r['relation'])}: {_count(r['samples'], 'sample')}")
    return 0


def _heard_by_voice(store: KnowledgeStore) -> set[str]:
    """The grammar words of the names the speech recogniser listens for: the grammar's own
    and the most recently taught (``names_to_listen_for``, the agent's own choice); a name
    left out is still seen and understood when typed."""
    own = Grammar.load().objects
    chosen = names_to_listen_for(store.names_newest_first(), own)
    return set(filter(None, map(grammar_name, own))) | set(chosen.heard)


def _names(*values: str) -> list[str]:
    """Every NAME argument through the one normaliser, before the database is opened."""
    return [normalize_name(v) for v in values]


def _forget(args) -> int:
    (name,) = _names(" ".join(args.name))
    with _open(args) as store:
        removed = store.forget(name)
    print(f"Forgot {name} ({_count(removed, 'sample')}).")
    return 0


def _rename(args) -> int:
    old, new = _names(args.old, args.new)
    with _open(args) as store:
        store.rename(old, new)
    print(f"Renamed {old} to {new}.")
    return 0


def _merge(args) -> int:
    source, target = _names(args.source, args.target)
    with _open(args) as store:
        store.merge(source, target)
    print(f"Merged {source} into {target}.")
    return 0


def _export(args) -> int:
    # Refused before the database is opened: a missing folder or a file that exists.
    _check_destination(Path(args.file), args.force)
    with _open(args) as store:
        result = export_bundle(store, args.file, overwrite=args.force)
    if args.json:
        print(json.dumps({"file": args.file, **result}, indent=2))
    else:
        print(f"Exported {_count(result['objects'], 'object')}, "
              f"{_count(result['samples'], 'sample')} and "
              f"{_count(result['relation_samples'], 'relation sample')} to {_shown(args.file)}.")
    return 0


def _import(args) -> int:
    # Validate the file completely before the database is even opened (or created); an
    # empty bundle does not open it at all (no new file, no history row).
    bundle = read_bundle(Path(args.file))
    if bundle.is_empty:
        result = add_bundle(None, bundle)
    else:
        with _open(args, create=True) as store:
            result = add_bundle(store, bundle)
    result = {"objects": len(bundle.names), **result}
    if args.json:
        print(json.dumps({"file": args.file, **result}, indent=2))
    else:
        skipped = result["skipped_samples"] + result["skipped_relation_samples"]
        note = f" (skipped {skipped} already known)" if skipped else ""
        print(f"Imported {_count(result['samples'], 'sample')} of "
              f"{_count(result['objects'], 'object')} and "
              f"{_count(result['relation_samples'], 'relation sample')} from "
              f"{_shown(args.file)}{note}.")
    return 0


def _count(n: int, noun: str) -> str:
    return f"{n} {noun}" if n == 1 else f"{n} {noun}s"


def _shown(value) -> str:
    return terminal_text(value)
