"""``kille-voice config show``: the settings tree in effect, and where each value came from."""

from __future__ import annotations

import argparse
import json


def add_settings_arguments(parser: argparse.ArgumentParser) -> None:
    """``--config FILE`` and ``--set stage.key=value``, for every command that builds stages."""
    parser.add_argument("--config", metavar="FILE",
                        help="a TOML settings file (default: KILLE_CONFIG, else "
                             "~/.config/kille-voice/config.toml when it exists)")
    parser.add_argument("--set", dest="overrides", action="append", default=[],
                        metavar="STAGE.KEY=VALUE", help="change one setting (repeatable)")


def register(groups) -> None:
    config = groups.root.add_parser("config", help="the settings in effect")
    sub = config.add_subparsers(dest="config_command", metavar="ACTION")
    show = sub.add_parser("show", help="print every stage's settings and where each came from")
    add_settings_arguments(show)
    show.add_argument("--json", action="store_true", help="one JSON object: stage -> key -> "
                                                          "{value, source}")
    show.set_defaults(func=_show)
    config.set_defaults(func=lambda args: config.print_help() or 2)


def _show(args) -> int:
    from kille_voice.settings import load_settings, show  # lazy: heavy (SciPy: every stage)

    settings, sources = load_settings(args.config, args.overrides)
    if args.json:
        tree: dict = {}
        for stage, key, value in settings.items():
            shown = str(value) if value is not None and not isinstance(
                value, (bool, int, float, str)) else value
            tree.setdefault(stage, {})[key] = {"value": shown, "source": sources[f"{stage}.{key}"]}
        print(json.dumps(tree, indent=2))
    else:
        print("\n".join(show(settings, sources)))
    return 0
