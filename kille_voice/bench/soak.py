"""Soak: thousands of scripted tutor turns against one database; memory and latency over time.

The turns go through the dialogue layer as typed text (``Agent.handle_text``: parser ->
``DialoguePolicy`` -> ``KnowledgeStore`` and the object and relation recognisers), each with
a scene perceived beforehand from rendered frames (rendering and SIFT are done once per
scene, so the figures are the dialogue's, the store's and the recognisers' own). The script
cycles through learn, recognise, relation, describe, mislabel + merge, list and forget, so the
database stays bounded and any growth in memory or latency is a leak, not more knowledge.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

from kille_voice.agent import Agent
from kille_voice.bench.common import percentile, resident_mb
from kille_voice.knowledge.store import KnowledgeStore
from kille_voice.language.grammar import Grammar
from kille_voice.nlu.parse import IntentParser
# Imported here, not on first use, so that the recognisers' libraries are loaded before
# the first memory reading: "start" is the agent ready to talk, not half-way through imports.
import kille_voice.perception.match  # noqa: F401  (OpenCV, FLANN)
from kille_voice.perception.pipeline import Perceiver
import kille_voice.perception.relations  # noqa: F401  (scikit-learn)
from kille_voice.sources.synthetic import SceneObject, render_scene

# Objects whose names do not sound alike, so the agent learns without asking "did you say?".
NAMES = ("apple", "banana", "bear", "car", "gnome", "shoe")
YAWS = (0.0, 25.0, 12.0, -20.0)




class Scenes:
    """Perceived views of single objects (several yaws) and of left/right pairs, made once."""

    def __init__(self, names=NAMES, yaws=YAWS) -> None:
        perceiver = Perceiver()
        self.single = {}
        for i, name in enumerate(names):
            for j, yaw in enumerate(yaws):
                frame = render_scene([SceneObject(name, (0.0, 0.0, 850.0), yaw)], seed=10 * i + j)
                self.single[name, yaw] = perceiver.perceive(frame)
        self.pair = {}
        for i, name in enumerate(names):
            other = names[(i + 1) % len(names)]
            frame = render_scene([SceneObject(name, (-180.0, 0.0, 850.0), 10.0),
                                  SceneObject(other, (180.0, 0.0, 850.0), -10.0)], seed=100 + i)
            self.pair[name, other] = perceiver.perceive(frame)


def script_round(r: int, scenes: Scenes, names=NAMES) -> list[tuple[object, str]]:
    """One round of the scripted session: (view, typed sentence) pairs."""
    n = len(names)
    a, b, wrong = names[r % n], names[(r + 1) % n], names[(r + 3) % n]
    one = scenes.single
    pair = scenes.pair[a, b]
    return [
        (one[a, YAWS[0]], f"this is a {a}"),
        (one[a, YAWS[1]], f"this is a {a}"),
        (one[a, YAWS[2]], "what is this"),
        (one[b, YAWS[0]], f"this is a {b}"),
        (one[b, YAWS[2]], "what is this"),
        (pair, f"the {a} is to the left of the {b}"),
        (pair, "where are these"),
        (one[a, YAWS[3]], f"this is a {wrong}"),         # the tutor misnames a view ...
        (one[a, YAWS[3]], f"when i said {wrong} i meant {a}"),   # ... and repairs it
        (None, "what do you know"),
        (one[a, YAWS[2]], f"forget the {a}"),
        (one[b, YAWS[1]], "what is this"),
    ]


@dataclass(frozen=True)
class SoakSettings:
    turns: int = 10_000
    block: int = 1_000          # latency percentiles and memory per this many turns

    def __post_init__(self) -> None:
        if self.turns < 1 or self.block < 1:
            raise ValueError("turns and block must be at least 1")


def soak(path: Path, settings: SoakSettings = SoakSettings(),
         progress: Callable[[dict], None] | None = None) -> dict:
    """Run ``settings.turns`` scripted turns against the database at ``path``."""
    scenes = Scenes()
    parser = IntentParser(Grammar.load())
    acts: dict[str, int] = {}
    blocks = []
    latencies: list[float] = []
    cpu: list[float] = []     # CPU time per turn: what other processes' load cannot inflate
    turns = 0
    with KnowledgeStore(path) as store:
        agent = Agent(store, parser=parser, engine_kind=None)
        agent.greet()
        # Load the parser's language model before the first reading, so that "start" is the
        # agent ready to talk (the recognisers' libraries are imported with this module).
        parser.parse("what is this", known_objects=(), known_relations=())
        rss_start = resident_mb()
        r = 0
        while turns < settings.turns:
            for view, text in script_round(r, scenes):
                if turns >= settings.turns:
                    break
                agent.view = view
                t0, c0 = time.perf_counter(), time.process_time()
                replies = agent.handle_text(text).replies
                if replies and replies[-1].act.value == "clarify":
                    replies = agent.handle_text("yes").replies   # "Did you say ...?" -> yes
                latencies.append((time.perf_counter() - t0) * 1000)
                cpu.append((time.process_time() - c0) * 1000)
                for turn in replies:
                    acts[turn.act.value] = acts.get(turn.act.value, 0) + 1
                turns += 1
                # The transcript is the caller's to keep; a soak would only measure it.
                agent.history.clear()
                if turns % settings.block == 0 or turns == settings.turns:
                    block = _block(turns, latencies, cpu, store)
                    blocks.append(block)
                    latencies, cpu = [], []
                    if progress is not None:
                        progress(block)
            r += 1
        rss_end = resident_mb()
        integrity = store.integrity_check()
        counts = store.counts()
    p50 = [b["p50_ms"] for b in blocks]
    return {
        "turns": turns, "driver": "Agent.handle_text + DialoguePolicy (nlu parser)",
        "rss_start_mb": round(rss_start, 1), "rss_end_mb": round(rss_end, 1),
        "rss_growth_mb": round(rss_end - rss_start, 1),
        "rss_growth_after_first_block_mb": round(rss_end - blocks[0]["rss_mb"], 1),
        "p50_first_block_ms": p50[0], "p50_last_block_ms": p50[-1],
        "cpu_p50_first_block_ms": blocks[0]["cpu_p50_ms"],
        "cpu_p50_last_block_ms": blocks[-1]["cpu_p50_ms"],
        "blocks": blocks, "acts": dict(sorted(acts.items())),
        "integrity": integrity, "store": counts,
    }


def _block(turns: int, latencies: list[float], cpu: list[float], store) -> dict:
    values, cpu_values = np.asarray(latencies), np.asarray(cpu)
    return {"turns": turns, "p50_ms": round(percentile(values, 50), 2),
            "p99_ms": round(percentile(values, 99), 2),
            "max_ms": round(float(values.max()), 2),
            "cpu_p50_ms": round(percentile(cpu_values, 50), 2),
            "cpu_p99_ms": round(percentile(cpu_values, 99), 2),
            "rss_mb": round(resident_mb(), 1),
            "samples_stored": len(store.sample_ids())}
