"""``kille-voice knowledge list|forget|rename|merge|export|import``: the store from the shell."""

from __future__ import annotations

import argparse
import json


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
    p.add_argument("--json", action="store_true", help="print JSON")
    p = add("import", "add the knowledge in an exported file (all of it or none)", _import)
    p.add_argument("file", metavar="FILE")
    p.add_argument("--json", action="store_true", help="print JSON")


def _open(args, create: bool = False):
    from kille_voice.config import default_db_path
    from kille_voice.knowledge.store import KnowledgeStore

    return KnowledgeStore(default_db_path(args.db), create=create)


def _list(args) -> int:
    from kille_voice.config import default_db_path
    from kille_voice.knowledge.store import KnowledgeStore

    path = default_db_path(args.db)
    objects: list = []
    relations: list = []
    if path.exists():  # listing must not create a database as a side effect
        with KnowledgeStore(path) as store:
            objects = [{"name": o.name, "samples": o.samples} for o in store.objects()]
            relations = [{"relation": r, "samples": n} for r, n in store.relations()]
    if args.json:
        print(json.dumps({"db": str(path), "objects": objects, "relations": relations},
                         indent=2))
        return 0
    if not objects:
        print(f"I don't know any objects yet ({path}).")
    else:
        print(f"Objects ({len(objects)}):")
        for o in objects:
            print(f"  {o['name']}: {_count(o['samples'], 'sample')}")
    if relations:
        print(f"Relations ({len(relations)}):")
        for r in relations:
            print(f"  {r['relation']}: {_count(r['samples'], 'sample')}")
    return 0


def _forget(args) -> int:
    name = " ".join(args.name)
    with _open(args) as store:
        removed = store.forget(name)
    print(f"Forgot {name.strip().lower()} ({_count(removed, 'sample')}).")
    return 0


def _rename(args) -> int:
    with _open(args) as store:
        store.rename(args.old, args.new)
    print(f"Renamed {args.old} to {args.new}.")
    return 0


def _merge(args) -> int:
    with _open(args) as store:
        store.merge(args.source, args.target)
    print(f"Merged {args.source} into {args.target}.")
    return 0


def _export(args) -> int:
    from kille_voice.knowledge.bundle import export_bundle

    with _open(args) as store:
        result = export_bundle(store, args.file)
    if args.json:
        print(json.dumps({"file": args.file, **result}, indent=2))
    else:
        print(f"Exported {_count(result['objects'], 'object')}, "
              f"{_count(result['samples'], 'sample')} and "
              f"{_count(result['relation_samples'], 'relation sample')} to {args.file}.")
    return 0


def _import(args) -> int:
    from kille_voice.knowledge.bundle import read_bundle

    from pathlib import Path

    # Validate the file completely before the database is even opened (or created).
    bundle = read_bundle(Path(args.file))
    with _open(args, create=True) as store:
        result = store.add_many(bundle.samples, bundle.relation_samples,
                                empty_objects=bundle.names, kind="imported")
    result = {"objects": len(bundle.names), **result}
    if args.json:
        print(json.dumps({"file": args.file, **result}, indent=2))
    else:
        skipped = result["skipped_samples"] + result["skipped_relation_samples"]
        note = f" (skipped {skipped} already known)" if skipped else ""
        print(f"Imported {_count(result['samples'], 'sample')} of "
              f"{_count(result['objects'], 'object')} and "
              f"{_count(result['relation_samples'], 'relation sample')} from {args.file}{note}.")
    return 0


def _count(n: int, noun: str) -> str:
    return f"{n} {noun}" if n == 1 else f"{n} {noun}s"
