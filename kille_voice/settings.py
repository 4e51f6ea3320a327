"""AgentSettings: every stage's settings in one tree, from defaults, a TOML file and --set.

Each stage keeps its own frozen, validated settings class beside its code (the matcher's
``MatcherSettings``, the dialogue's ``DialogueSettings``, ...); this module only gathers
them, so a user can change any of them from ``run`` and see what is in effect:

    [matcher]                     # ~/.config/kille-voice/config.toml, or --config FILE
    unknown_below = 0.12

    kille-voice run --set dialogue.confirm_below=0.6
    kille-voice config show       # the tree in effect, and where each value came from

A value is checked against the field's type here and against the stage's own rules by its
``__post_init__``; either failure is one sentence naming the file (and key) or the --set.
"""

from __future__ import annotations

import dataclasses
import os
import tomllib
import typing
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable, Mapping

from kille_voice.asr.factory import find_vosk_model
from kille_voice.asr.sphinx_engine import SphinxSettings
from kille_voice.asr.vosk_engine import VoskSettings
from kille_voice.audio.capture import EndpointerSettings, PushToTalkSettings
from kille_voice.dialogue.settings import DialogueSettings
from kille_voice.errors import KilleError
from kille_voice.nlu.parse import ParserSettings
from kille_voice.perception.features import FeatureSettings
from kille_voice.perception.match import MatcherSettings
from kille_voice.perception.relations import RelationSettings
from kille_voice.perception.segment import SegmentSettings
from kille_voice.perception.views import ViewSettings

CONFIG_ENV = "KILLE_CONFIG"
MAX_CONFIG_BYTES = 64 * 1024     # a settings file is a few lines; anything larger is not one


class SettingsError(KilleError):
    """A settings file or --set that names no setting, or gives it a value it cannot take."""


@dataclass(frozen=True)
class AgentSettings:
    """The stage settings the agent is built from, one field a stage (pipeline order)."""

    endpointer: EndpointerSettings = field(default_factory=EndpointerSettings)
    push_to_talk: PushToTalkSettings = field(default_factory=PushToTalkSettings)
    sphinx: SphinxSettings = field(default_factory=SphinxSettings)
    vosk: VoskSettings = field(default_factory=VoskSettings)
    parser: ParserSettings = field(default_factory=ParserSettings)
    dialogue: DialogueSettings = field(default_factory=DialogueSettings)
    segment: SegmentSettings = field(default_factory=SegmentSettings)
    features: FeatureSettings = field(default_factory=FeatureSettings)
    matcher: MatcherSettings = field(default_factory=MatcherSettings)
    views: ViewSettings = field(default_factory=ViewSettings)
    relations: RelationSettings = field(default_factory=RelationSettings)

    @classmethod
    def stages(cls) -> tuple[str, ...]:
        return tuple(f.name for f in dataclasses.fields(cls))

    def engine_options(self, kind: str, push_to_talk: bool = False) -> dict[str, Any]:
        """The keyword the engine factory takes for ``kind`` ("auto" resolved as it would
        be); nothing when that engine's settings are the defaults, so the factory's own
        choice (an adapted model's thresholds, say) stands. With ``push_to_talk``,
        PocketSphinx runs its phone loop in turn (``SphinxSettings.parallel_phone_loop``:
        beside the grammar pass it made push-to-talk's reply later, bench live)."""
        if kind == "auto":
            kind = "vosk" if find_vosk_model(None) is not None else "sphinx"
        chosen = self.vosk if kind == "vosk" else self.sphinx
        if push_to_talk and kind == "sphinx" and chosen.parallel_phone_loop:
            chosen = dataclasses.replace(chosen, parallel_phone_loop=False)
        return {} if chosen == type(chosen)() else {"settings": chosen}

    def items(self) -> Iterable[tuple[str, str, Any]]:
        """(stage, key, value) for every setting, in pipeline order; a nested settings
        object's fields are keys with a dot (``matcher`` ``describe.max_distance``)."""
        for stage in self.stages():
            for key, value in _flat(getattr(self, stage)):
                yield stage, key, value


def _flat(settings, prefix: str = "") -> Iterable[tuple[str, Any]]:
    for f in dataclasses.fields(settings):
        value = getattr(settings, f.name)
        if dataclasses.is_dataclass(value):
            yield from _flat(value, f"{prefix}{f.name}.")
        else:
            yield f"{prefix}{f.name}", value


def _replaced(settings, given: Mapping[str, Any]):
    """A copy of ``settings`` with ``given`` (dotted keys reach nested settings) applied."""
    direct = {k: v for k, v in given.items() if "." not in k}
    nested: dict[str, dict[str, Any]] = {}
    for key, value in given.items():
        if "." in key:
            head, rest = key.split(".", 1)
            nested.setdefault(head, {})[rest] = value
    for head, inner in nested.items():
        direct[head] = _replaced(getattr(settings, head), inner)
    return dataclasses.replace(settings, **direct)


_DEFAULTS = AgentSettings()       # frozen: one copy serves every lookup of a default


def default_config_path() -> Path:
    """``KILLE_CONFIG``, else the user's configuration folder (platformdirs)."""
    env = os.environ.get(CONFIG_ENV)
    if env:
        return Path(env)
    import platformdirs  # a small pure-Python package; only asked when no path is given

    return Path(platformdirs.user_config_dir("kille-voice")) / "config.toml"


def load_settings(config: str | Path | None = None, overrides: Iterable[str] = (),
                  ) -> tuple[AgentSettings, dict[str, str]]:
    """The settings in effect and, for each ``stage.key``, where its value came from.

    ``config`` is a TOML file that must exist; with None the default location is read when
    it exists. ``overrides`` are ``stage.key=value`` strings, applied last.
    """
    path = Path(config) if config is not None else default_config_path()
    explicit = config is not None
    values: dict[str, dict[str, Any]] = {}
    sources: dict[str, str] = {}
    if path.is_file() or explicit:
        for stage, key, value in _read_toml(path):
            values.setdefault(stage, {})[key] = value
            sources[f"{stage}.{key}"] = str(path)
    for text in overrides:
        stage, key, raw = _split_override(text)
        values.setdefault(stage, {})[key] = _parse(stage, key, raw, f"--set {text}")
        sources[f"{stage}.{key}"] = "--set"
    built = {}
    for stage, given in values.items():
        try:
            built[stage] = _replaced(_default(stage), given)
        except ValueError as exc:
            where = sorted({sources[f"{stage}.{k}"] for k in given})
            raise SettingsError(f"{' and '.join(where)}: [{stage}] {str(exc).rstrip('.')}.") \
                from None
    settings = AgentSettings(**built)
    for stage, key, _ in settings.items():
        sources.setdefault(f"{stage}.{key}", "default")
    return settings, sources


def show(settings: AgentSettings, sources: Mapping[str, str]) -> list[str]:
    """The tree as TOML-like lines, each value with where it came from."""
    lines: list[str] = []
    current = None
    for stage, key, value in settings.items():
        if stage != current:
            if current is not None:
                lines.append("")
            lines.append(f"[{stage}]")
            current = stage
        lines.append(f"{key} = {_toml_value(value)}    # {sources.get(f'{stage}.{key}', 'default')}")
    return lines


# --------------------------------------------------------------------------- parsing

def _read_toml(path: Path) -> Iterable[tuple[str, str, Any]]:
    try:
        with path.open("rb") as handle:
            data = handle.read(MAX_CONFIG_BYTES + 1)
    except OSError as exc:
        raise SettingsError(f"The settings file {path} cannot be read "
                            f"({exc.strerror or exc}).") from None
    if len(data) > MAX_CONFIG_BYTES:
        raise SettingsError(f"{path}: a settings file is at most {MAX_CONFIG_BYTES // 1024} KB.")
    try:
        tree = tomllib.loads(data.decode("utf-8"))
    except UnicodeDecodeError:
        raise SettingsError(f"{path} is not UTF-8 text.") from None
    except tomllib.TOMLDecodeError as exc:
        raise SettingsError(f"{path}: {exc}.") from None
    for stage, table in tree.items():
        _check_stage(stage, str(path))
        if not isinstance(table, dict):
            raise SettingsError(f"{path}: {stage} must be a table ([{stage}]) of settings.")
        for key, value in _flat_table(table):
            yield stage, key, _typed(stage, key, value, str(path))


def _flat_table(table: Mapping[str, Any], prefix: str = "") -> Iterable[tuple[str, Any]]:
    """A TOML table's keys, a sub-table's (``[matcher.describe]``) with a dot."""
    for key, value in table.items():
        if isinstance(value, dict):
            yield from _flat_table(value, f"{prefix}{key}.")
        else:
            yield f"{prefix}{key}", value


def _split_override(text: str) -> tuple[str, str, str]:
    name, sep, raw = text.partition("=")
    stage, dot, key = name.strip().partition(".")
    if not sep or not dot or not key:
        raise SettingsError(f"--set {text}: write it as stage.key=value, "
                            "for example --set dialogue.confirm_below=0.6.")
    return stage, key.strip(), raw.strip()


def _check_stage(stage: str, where: str) -> None:
    if stage not in AgentSettings.stages():
        raise SettingsError(f"{where}: there is no stage {stage!r}; the stages are "
                            f"{', '.join(AgentSettings.stages())}.")


def _default(stage: str):
    return getattr(_DEFAULTS, stage)


def _hint(stage: str, key: str, where: str):
    _check_stage(stage, where)
    names = [name for name, _ in _flat(_default(stage))]
    if key not in names:
        raise SettingsError(f"{where}: [{stage}] has no setting {key!r}; it has "
                            f"{', '.join(names)}.")
    owner = _default(stage)
    *path, last = key.split(".")
    for part in path:
        owner = getattr(owner, part)
    return typing.get_type_hints(type(owner))[last]


def _kinds(hint) -> tuple[set[type], bool]:
    """The plain types a field takes, and whether it may be None."""
    args = typing.get_args(hint) or (hint,)
    kinds = {a for a in args if a is not type(None)}
    return kinds, type(None) in args


def _parse(stage: str, key: str, raw: str, where: str) -> Any:
    """A --set value, read as the field's type."""
    kinds, optional = _kinds(_hint(stage, key, where))
    if optional and raw.lower() in ("none", ""):
        return None
    if bool in kinds:
        if raw.lower() in ("true", "yes", "on", "1"):
            return True
        if raw.lower() in ("false", "no", "off", "0"):
            return False
    for kind in (int, float):
        if kind in kinds:
            try:
                return kind(raw)
            except ValueError:
                pass
    if str in kinds:
        return raw
    if Path in kinds:
        return Path(raw)
    raise SettingsError(f"{where}: {stage}.{key} takes {_kind_words(kinds, optional)}, "
                        f"not {raw!r}.")


def _typed(stage: str, key: str, value: Any, where: str) -> Any:
    """A TOML value, checked against the field's type (an integer serves as a float)."""
    kinds, optional = _kinds(_hint(stage, key, where))
    if isinstance(value, bool):
        if bool in kinds:
            return value
    elif isinstance(value, int) and (int in kinds or float in kinds):
        return value if int in kinds else float(value)
    elif isinstance(value, float) and float in kinds:
        return value
    elif isinstance(value, str):
        if str in kinds:
            return value
        if Path in kinds:
            return Path(value)
        if optional and value.lower() == "none":
            return None
    raise SettingsError(f"{where}: {stage}.{key} takes {_kind_words(kinds, optional)}, "
                        f"not {value!r}.")


def _kind_words(kinds: set[type], optional: bool) -> str:
    words = {bool: "true or false", int: "a whole number", float: "a number",
             str: "text", Path: "a path"}
    said = [words.get(k, k.__name__) for k in (bool, int, float, str, Path) if k in kinds]
    return " or ".join(said + (["none"] if optional else []))


def _toml_value(value: Any) -> str:
    if value is None:
        return '"none"'
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (int, float)):
        return repr(value)
    return '"' + str(value).replace("\\", "\\\\").replace('"', '\\"') + '"'
