"""``eval agreement``: relation judgements of two volunteers and the system (thesis 5.2).

Input: the layout of the thesis's Table 24 (tests/data/table24_judgements.tsv), tab-separated
with the columns position, volunteer1, v1_agrees_with_system, volunteer2,
v2_agrees_with_system, system (volunteer1, volunteer2 and system are required). A system
answer "left (reversed)" is the thesis's note that the system said "left" about the objects
in reversed roles. By default it counts as "left", what the system said (this reproduces
the standard kappa near 0.05 for volunteers against the system); ``reversed_as="counterpart"``
counts it as the counterpart ("right"), which gives the column totals of the printed Table 9.
The printed Tables 9 and 10 match neither reading cell for cell (their left and right rows
differ from Table 24's raw judgements), so both readings are reported from the raw data.

Output: the confusion matrices of Tables 6 and 7 (volunteer 2 in rows, volunteer 1 in
columns - the thesis's text says the opposite, but its printed totals are those of this
orientation), 9 and 10 (both volunteers' 64 judgements in rows, the system in columns),
7 and 10 with close and near merged, and Cohen's kappa two ways:

* standard: (p_o - p_e) / (1 - p_e), as sklearn.metrics.cohen_kappa_score computes it;
* thesis: (A - p_e) / (N - p_e), with A the count of agreements, N the count of judgements
  and p_e the chance agreement as a proportion - a count minus a proportion, which inflates
  kappa (volunteers: thesis 0.529, standard 0.431).
"""

from __future__ import annotations

from collections import Counter
from pathlib import Path
from typing import Any, Sequence

from kille_voice.errors import DataFileError
from kille_voice.eval.tsv import read_tsv

KNOWN_COLUMNS = ("position", "volunteer1", "v1_agrees_with_system", "volunteer2",
                 "v2_agrees_with_system", "system")
REQUIRED_COLUMNS = ("volunteer1", "volunteer2", "system")
THESIS_ORDER = ("behind", "front", "left", "right", "close", "near")
MERGED = {"close": "close/near", "near": "close/near"}
_REVERSED = "(reversed)"
REVERSED_READINGS = ("literal", "counterpart")
# The counterparts of the thesis's short judgement names (cf. grammars/relations.tsv).
SHORT_COUNTERPARTS = {"left": "right", "right": "left", "front": "behind", "behind": "front",
                      "close": "close", "near": "near"}


def _label(text: str) -> str:
    text = " ".join(text.lower().split())
    if text.endswith(_REVERSED):
        text = text[: -len(_REVERSED)].strip()
    return text


def read_judgements(path: str | Path) -> dict[str, list[Any]]:
    """Column name -> values; DataFileError naming the file for anything unusable."""
    path = Path(path)
    header, rows = read_tsv(path, "judgements")
    unknown = [h for h in header if h not in KNOWN_COLUMNS]
    if unknown:
        raise DataFileError(f"{path}: unknown column(s) {', '.join(unknown)}; expected "
                            f"{', '.join(KNOWN_COLUMNS)}.")
    missing = [c for c in REQUIRED_COLUMNS if c not in header]
    if missing:
        raise DataFileError(f"{path}: the column(s) {', '.join(missing)} are missing.")
    columns: dict[str, list[Any]] = {h: [] for h in header}
    for number, row in enumerate(rows, start=2):
        if len(row) != len(header):
            raise DataFileError(f"{path}:{number}: expected {len(header)} tab-separated "
                                f"fields, found {len(row)}.")
        for name, value in zip(header, row):
            value = value.strip()
            if name.endswith("agrees_with_system"):
                if value not in ("0", "1"):
                    raise DataFileError(f"{path}:{number}: {name} must be 0 or 1.")
                columns[name].append(int(value))
            elif name == "position":
                columns[name].append(value)
            else:
                if not _label(value):
                    raise DataFileError(f"{path}:{number}: the {name} judgement is empty.")
                columns[name].append(_label(value))
    if not columns["system"]:
        raise DataFileError(f"{path}: the judgements file has a header but no judgements.")
    columns["system_reversed"] = [0] * len(columns["system"])
    for i, row in enumerate(rows):
        raw = row[header.index("system")].lower()
        columns["system_reversed"][i] = int(raw.strip().endswith(_REVERSED))
    return columns


def thesis_kappa(a: Sequence[str], b: Sequence[str]) -> float:
    """The thesis's formula: (agreements - chance proportion) / (judgements - chance proportion)."""
    n = len(a)
    agreements = sum(x == y for x, y in zip(a, b))
    chance = chance_agreement(a, b)
    return (agreements - chance) / (n - chance)


def chance_agreement(a: Sequence[str], b: Sequence[str]) -> float:
    n = len(a)
    ca, cb = Counter(a), Counter(b)
    return sum(ca[k] * cb[k] for k in ca) / (n * n)


def standard_kappa(a: Sequence[str], b: Sequence[str]) -> float:
    from sklearn.metrics import cohen_kappa_score

    if set(a) == set(b) and len(set(a)) == 1:
        return 1.0   # sklearn returns nan when both always say the same single thing
    return float(cohen_kappa_score(list(a), list(b)))


def ordered_labels(*label_lists: Sequence[str]) -> list[str]:
    seen = set().union(*map(set, label_lists))
    known = [label for label in THESIS_ORDER if label in seen]
    merged_known = ["close/near"] if "close/near" in seen else []
    rest = sorted(seen - set(THESIS_ORDER) - {"close/near"})
    return known + merged_known + rest


def agreement_table(rows: Sequence[str], cols: Sequence[str], title: str,
                    row_name: str, col_name: str) -> dict[str, Any]:
    """A thesis-style confusion table with totals, agreement, chance and both kappas."""
    labels = ordered_labels(rows, cols)
    index = {label: i for i, label in enumerate(labels)}
    matrix = [[0] * len(labels) for _ in labels]
    for r, c in zip(rows, cols):
        matrix[index[r]][index[c]] += 1
    n = len(rows)
    row_counts, col_counts = Counter(rows), Counter(cols)
    return {
        "title": title,
        "rows": row_name,
        "columns": col_name,
        "labels": labels,
        "matrix": matrix,
        "row_totals": [sum(row) for row in matrix],
        "column_totals": [sum(matrix[i][j] for i in range(len(labels)))
                          for j in range(len(labels))],
        "agreement": [matrix[i][i] for i in range(len(labels))],
        "by_chance": [row_counts[l] * col_counts[l] / (n * n) for l in labels],
        "n": n,
        "agreements": sum(matrix[i][i] for i in range(len(labels))),
        "chance_agreement": chance_agreement(rows, cols),
        "kappa_standard": standard_kappa(rows, cols),
        "kappa_thesis": thesis_kappa(rows, cols),
    }


def evaluate_judgements(columns: dict[str, list[Any]],
                        reversed_as: str = "literal") -> dict[str, Any]:
    if reversed_as not in REVERSED_READINGS:
        raise ValueError(f"reversed_as must be one of {', '.join(REVERSED_READINGS)}")
    v1, v2 = columns["volunteer1"], columns["volunteer2"]
    system = [SHORT_COUNTERPARTS.get(answer, answer) if flag and reversed_as == "counterpart"
              else answer for answer, flag in zip(columns["system"], columns["system_reversed"])]
    humans, answers = v1 + v2, system + system

    def m(labels: Sequence[str]) -> list[str]:
        return [MERGED.get(label, label) for label in labels]

    tables = {
        "table6": agreement_table(v2, v1, "Table 6: agreement between the volunteers",
                                  "volunteer 2", "volunteer 1"),
        "table7": agreement_table(m(v2), m(v1), "Table 7: agreement between the volunteers, "
                                  "close and near merged", "volunteer 2", "volunteer 1"),
        "table9": agreement_table(humans, answers, "Table 9: volunteers against the system",
                                  "volunteers", "system"),
        "table10": agreement_table(m(humans), m(answers), "Table 10: volunteers against the "
                                   "system, close and near merged", "volunteers", "system"),
    }
    result: dict[str, Any] = {
        "n_positions": len(system),
        "tables": tables,
        "kappa": {
            "volunteers": _kappas(tables["table6"]),
            "volunteers_merged": _kappas(tables["table7"]),
            "volunteers_vs_system": _kappas(tables["table9"]),
            "volunteers_vs_system_merged": _kappas(tables["table10"]),
        },
        "system_reversed_answers": sum(columns["system_reversed"]),
        "reversed_as": reversed_as,
    }
    # Table 8: the volunteers also said whether they found the system's answer acceptable.
    if "v1_agrees_with_system" in columns and "v2_agrees_with_system" in columns:
        result["table8"] = {
            "volunteer1": _acceptance(v1, system, columns["v1_agrees_with_system"]),
            "volunteer2": _acceptance(v2, system, columns["v2_agrees_with_system"]),
        }
    return result


def _kappas(table: dict[str, Any]) -> dict[str, float]:
    return {"standard": table["kappa_standard"], "thesis": table["kappa_thesis"]}


def _acceptance(volunteer: Sequence[str], system: Sequence[str],
                agrees: Sequence[int]) -> dict[str, int]:
    correct = sum(agrees)
    return {"incorrect": len(agrees) - correct, "correct": correct,
            "exactly_correct": sum(v == s for v, s in zip(volunteer, system)),
            "guesses": len(agrees)}


def evaluate_file(path: str | Path, reversed_as: str = "literal") -> dict[str, Any]:
    result = evaluate_judgements(read_judgements(path), reversed_as)
    result["data"] = str(path)
    return result


def format_table(table: dict[str, Any]) -> str:
    labels = table["labels"]
    corner = f"{table['rows']} \\ {table['columns']}"
    first = max(len(corner), len("By chance")) + 2
    cell = max(8, max(len(label) for label in labels) + 2)
    header = corner.ljust(first) + "".join(l.rjust(cell) for l in labels) + "total".rjust(cell)
    lines = [table["title"], header]
    for label, row, total in zip(labels, table["matrix"], table["row_totals"]):
        lines.append(label.ljust(first) + "".join(str(v).rjust(cell) for v in row)
                     + str(total).rjust(cell))
    lines.append("total".ljust(first) + "".join(str(v).rjust(cell)
                                                for v in table["column_totals"])
                 + str(table["n"]).rjust(cell))
    lines.append("Agreement".ljust(first) + "".join(str(v).rjust(cell)
                                                    for v in table["agreement"])
                 + str(table["agreements"]).rjust(cell))
    lines.append("By chance".ljust(first) + "".join(f"{v:.5f}".rjust(cell)
                                                    for v in table["by_chance"])
                 + f"{table['chance_agreement']:.5f}".rjust(cell))
    lines.append(f"Cohen's kappa, standard (sklearn): {table['kappa_standard']:.3f}   "
                 f"thesis formula ({table['agreements']} - {table['chance_agreement']:.5f}) / "
                 f"({table['n']} - {table['chance_agreement']:.5f}): {table['kappa_thesis']:.3f}")
    return "\n".join(lines)


def format_report(result: dict[str, Any]) -> str:
    parts = [format_table(result["tables"][key])
             for key in ("table6", "table7", "table9", "table10")]
    if "table8" in result:
        t8 = result["table8"]
        parts.append("Table 8: the system's answers as judged by the volunteers\n"
                     f"{'':18}{'volunteer 1':>12}{'volunteer 2':>12}\n"
                     + "\n".join(f"{name:18}{t8['volunteer1'][key]:>12}{t8['volunteer2'][key]:>12}"
                                 for name, key in (("incorrect", "incorrect"),
                                                   ("correct", "correct"),
                                                   ("exactly correct", "exactly_correct"),
                                                   ("guesses", "guesses"))))
    return "\n\n".join(parts)
