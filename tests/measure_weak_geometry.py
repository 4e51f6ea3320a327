"""Weak geometry plus appearance at the sides (issue 14.1: 45/90/270/315 degrees, goal >= 85%).

After one presentation (-60..+60 degrees) most side misses are "unknown" at 90 and 270
degrees, 30 degrees past the last view shown: the instance matcher finds too few
geometrically consistent matches (``MatcherSettings.min_inliers``, 7). The rule measured
here (``ObjectMatcher.predict``'s ``agreeing``): a view short of acceptance whose best name
still has ``weak_min_inliers`` (4) verified inliers, affine and 3-D checked, is named as it
when the view's appearance (size, shape and colours, what the back guess compares:
``describe.BackGuesser.agreeing``) agrees with that name's stored views and with no other
taught name's. Weak geometry plus matching appearance, instead of either alone.

    python tests/measure_weak_geometry.py [--sets tuning|held-out|fresh] [--keep DIR]

runs ``eval objects --protocol rotation`` (the same ``run_protocol``; the thesis's recognisers
only with ``--with-thesis``) on each set's datasets twice, with the agent's recogniser
without the rule (``weak_min_inliers=0``) and as it is (with it), and
prints, per dataset, the 45/90/270/315 figure (``goal.accuracy``), the backs, and the
never-taught views named (``unknown.left_out`` / ``unknown.one_taught``: named by the
verdict, and named or back-guessed). ``--sets baseline`` runs the baseline protocol
(tuning seeds) instead. Datasets are rendered into ``--keep DIR`` (reused when there;
1-2 minutes each on 2 cores) or a temporary folder.

Tuning sets: synthetic seeds 0-1 and studio seeds 1-3 (the matcher's own). Held out: studio
0, 4 and 5, synthetic 2 and 3 (each scored once for the matcher before). Fresh, never used
for this matcher: studio 6 and 7, synthetic 4. Second tuning sets (``--sets tuning2``):
studio seeds 8-10 and synthetic 5-6, rendered for the never-taught refusal (issue 14), since
the first show no never-taught view named and so no refusal rule can be chosen on them:
``MatcherSettings.colour_check_below`` and ``BackGuessSettings.agreeing_max_distance`` and
``min_dominant_share`` were chosen there (the category protocol's studio seeds 8-9 too), then
scored once on the held-out and fresh sets. Third tuning sets (``--sets tuning3``): studio
seeds 11-14 and synthetic 7-8, rendered when the second showed no never-taught view named
(h14b): ``MatcherSettings.very_unlike_check_below`` and
``BackGuessSettings.very_unlike_overlap`` were chosen on all three, then scored once on the
held-out and fresh sets.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from kille_voice.eval.dataset import (ObjectDataset, SyntheticSettings,  # noqa: E402
                                      write_synthetic_dataset)
from kille_voice.eval.objects import (ProjectRecogniser, ThesisRecogniser,  # noqa: E402
                                      run_protocol)
from kille_voice.perception.match import MatcherSettings  # noqa: E402
from kille_voice.sources.studio import write_dataset  # noqa: E402

SETS = {
    "tuning": (("synthetic", 0), ("synthetic", 1), ("studio", 1), ("studio", 2), ("studio", 3)),
    "held-out": (("studio", 0), ("studio", 4), ("studio", 5), ("synthetic", 2), ("synthetic", 3)),
    "fresh": (("studio", 6), ("studio", 7), ("synthetic", 4)),
    # rendered for the never-taught refusal (issue 14, h14): the old tuning sets show no
    # never-taught view named, so no refusal rule can be chosen on them
    "tuning2": (("studio", 8), ("studio", 9), ("studio", 10), ("synthetic", 5),
                ("synthetic", 6)),
    # rendered for the never-taught refusal's next round (issue 14, h14b): tuning2 shows no
    # never-taught view named any more, so nothing more can be chosen on it
    "tuning3": (("studio", 11), ("studio", 12), ("studio", 13), ("studio", 14),
                ("synthetic", 7), ("synthetic", 8)),
}


def dataset_for(root: Path, generator: str, seed: int, protocol: str) -> ObjectDataset:
    out = root / f"{generator}{seed}_{protocol}"
    if (out / "done").exists():
        return ObjectDataset.open(out)
    if generator == "studio":
        write_dataset(out, protocol, seed=seed)
    else:
        write_synthetic_dataset(out, SyntheticSettings(protocols=(protocol,), seed=seed))
    (out / "done").write_text("rendered by tests/measure_weak_geometry.py\n")
    return ObjectDataset.open(out)


def figures(data: dict) -> dict:
    """The figures compared, from a ``run_protocol(...).to_dict()``."""
    if data["protocol"] == "baseline":
        return {"baseline": f"{data['correct']}/{data['total']}"}
    left, one = data["unknown"]["left_out"], data["unknown"]["one_taught"]
    goal = data["goal"]
    views = 4 * len(data["objects"])
    return {"sides": f"{round(goal['accuracy'] * views)}/{views}",
            "sides_answered": f"{round(goal['answered_accuracy'] * views)}/{views}",
            "backs": f"{data['backs']['back_guess_answered']}/{data['backs']['views']}",
            "left_out": f"{left['named']}/{left['named_or_back_guessed']} of {left['views']}",
            "one_taught": f"{one['named']}/{one['named_or_back_guessed']} of {one['views']}",
            "strangers_named": [(n["object"], n["view"], n["answered"])
                                for n in left["named_as"] + one["named_as"]]}


def run(dataset: ObjectDataset, protocol: str, weak: bool, with_thesis: bool) -> dict:
    # the agent's recogniser passes the view's appearance (the rule); without the rule its
    # matcher never names a view short of acceptance
    recognisers = [ProjectRecogniser() if weak else
                   ProjectRecogniser(MatcherSettings(weak_min_inliers=0))]
    if with_thesis:
        recognisers.append(ThesisRecogniser("one"))
        if protocol == "rotation":
            recognisers.append(ThesisRecogniser("all"))
    return run_protocol(dataset, protocol, recognisers).to_dict()


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--sets", choices=sorted(SETS) + ["baseline"], default="tuning")
    parser.add_argument("--only", metavar="GENERATOR:SEED", action="append",
                        help="just these datasets of the set (repeatable)")
    parser.add_argument("--keep", metavar="DIR", help="render datasets here and reuse them")
    parser.add_argument("--json", action="store_true", help="one JSON line per dataset")
    parser.add_argument("--with-thesis", action="store_true",
                        help="run the thesis's recognisers beside it, as eval objects does "
                             "(its FLANN trees draw from the same random numbers; 3-4 times "
                             "slower)")
    args = parser.parse_args(argv)
    protocol = "baseline" if args.sets == "baseline" else "rotation"
    sets = SETS["tuning"] if args.sets == "baseline" else SETS[args.sets]
    if args.only:
        sets = tuple(s for s in sets if f"{s[0]}:{s[1]}" in args.only)
    with tempfile.TemporaryDirectory(prefix="kille-weak-") as tmp:
        root = Path(args.keep or tmp)
        for generator, seed in sets:
            dataset = dataset_for(root, generator, seed, protocol)
            row = {"dataset": f"{generator} {seed}", "protocol": protocol,
                   "before": figures(run(dataset, protocol, False, args.with_thesis)),
                   "after": figures(run(dataset, protocol, True, args.with_thesis))}
            print(json.dumps(row) if args.json else
                  f"{row['dataset']:12s} before {row['before']}\n{'':12s} after  {row['after']}",
                  flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
