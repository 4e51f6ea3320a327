"""``kille-voice eval relations`` and ``kille-voice eval agreement``."""

from __future__ import annotations

import json
from typing import Any

from kille_voice.errors import KilleError
from kille_voice.eval.agreement import evaluate_file as evaluate_agreement_file
from kille_voice.eval.agreement import format_report as format_agreement_report


def register(groups: Any) -> None:
    relations = groups.eval.add_parser(
        "relations", help="leave-one-out accuracy of the relation model against the thesis's",
        description="Leave-one-out accuracy of kille-voice's relation model and the thesis "
                    "baseline (LinearSVC on raw x, y, z) on a sample file in the layout of "
                    "thesis Table 25, or, with --synthetic, held-out accuracy on rendered "
                    "placements around a landmark (thesis Figure 13).")
    source = relations.add_mutually_exclusive_group(required=True)
    source.add_argument("--data", metavar="FILE.tsv",
                        help="relation samples: tab-separated relation, x, y, z (mm)")
    source.add_argument("--synthetic", action="store_true",
                        help="render 16 placements, teach three rounds, test on a fourth")
    relations.add_argument("--rounds", type=int, default=3,
                           help="teaching rounds for --synthetic (default 3)")
    relations.add_argument("--seed", type=int, default=0, help="seed for --synthetic")
    relations.add_argument("--contradictions", action="store_true",
                           help="instead of accuracy: teach the samples one by one in random "
                                "orders and count the lessons the dialogue would ask about "
                                "as against the earlier ones, honest and with the relation "
                                "swapped for its counterpart, per share")
    relations.add_argument("--json", action="store_true", help="print JSON")
    relations.set_defaults(func=run_relations)

    agreement = groups.eval.add_parser(
        "agreement", help="volunteers' and system's relation judgements: tables and kappa",
        description="Confusion matrices of thesis Tables 6, 7, 9 and 10 and Cohen's kappa, "
                    "standard and as the thesis computed it, from judgements in the layout "
                    "of thesis Table 24.")
    agreement.add_argument("--data", metavar="FILE.tsv", required=True,
                           help="judgements: position, volunteer1, v1_agrees_with_system, "
                                "volunteer2, v2_agrees_with_system, system")
    agreement.add_argument("--reversed", choices=("literal", "counterpart"), default="literal",
                           help="count a system answer marked '(reversed)' as what it said "
                                "(literal, default) or as its counterpart")
    agreement.add_argument("--json", action="store_true", help="print JSON")
    agreement.set_defaults(func=run_agreement)


def run_relations(args: Any) -> int:
    if args.contradictions:
        return _run_contradictions(args)
    if args.synthetic:
        from kille_voice.eval.relations import (  # lazy: heavy (SciPy)
            SyntheticSettings, evaluate_synthetic, format_synthetic)

        try:
            settings = SyntheticSettings(rounds=args.rounds, seed=args.seed)
        except ValueError as exc:
            raise KilleError(f"{exc}.") from None
        result = evaluate_synthetic(settings)
        print(json.dumps(result, indent=2) if args.json else format_synthetic(result))
        return 0
    from kille_voice.eval.relations import evaluate_file, format_report  # lazy: heavy (SciPy)

    result = evaluate_file(args.data)
    print(json.dumps(result, indent=2) if args.json else format_report(result))
    return 0


def _run_contradictions(args: Any) -> int:
    from kille_voice.eval.relation_checks import (  # lazy: heavy (SciPy)
        contradiction_rates, format_contradictions)
    from kille_voice.eval.relations import (  # lazy: heavy (OpenCV, the renderer)
        SyntheticSettings, read_relation_samples, synthetic_rounds)

    if args.synthetic:
        try:
            settings = SyntheticSettings(rounds=args.rounds, seed=args.seed)
        except ValueError as exc:
            raise KilleError(f"{exc}.") from None
        rows, _ = synthetic_rounds(settings, 0, settings.rounds)
        samples = [(r.placement.taught_label(r.round_index), r.vector) for r in rows]
        source = f"rendered placements, seed {args.seed}"
    else:
        samples = read_relation_samples(args.data)
        source = str(args.data)
    result = contradiction_rates(samples)
    print(json.dumps(result, indent=2) if args.json else format_contradictions(result, source))
    return 0


def run_agreement(args: Any) -> int:
    result = evaluate_agreement_file(args.data, reversed_as=args.reversed)
    print(json.dumps(result, indent=2) if args.json else format_agreement_report(result))
    return 0
