"""Small helpers the policy's parts share: building system turns, normalising names."""

from __future__ import annotations

from typing import Any, Sequence

from kille_voice.dialogue.replies import Phrase, phrase
from kille_voice.messages import DialogueAct, ObjectScore, SystemTurn
from kille_voice.language.names import plain_name as normal_name  # noqa: F401  (re-exported)


def system_turn(act: DialogueAct, text: str, objects: Sequence[ObjectScore] = (),
                relation: str | None = None, reply: str | None = None) -> SystemTurn:
    """A turn saying ``text``; its reply key is ``reply``, or the key ``text`` was made
    from (a ``replies.Phrase``), or "" for text joined from several sentences."""
    if reply is None:
        reply = text.key if isinstance(text, Phrase) else ""
    return SystemTurn(act=act, text=str(text), objects=tuple(objects), relation=relation,
                      reply=reply)


def error(key: str, **fields: Any) -> SystemTurn:
    """An honest answer to a request that cannot be carried out (nothing was stored)."""
    return system_turn(DialogueAct.ERROR, phrase(key, **fields))


def not_understood() -> SystemTurn:
    return system_turn(DialogueAct.NOT_UNDERSTOOD, phrase("not_understood"))
