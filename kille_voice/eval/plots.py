"""The evaluation's figures as PNG files (matplotlib, Agg backend: no display needed).

Each function takes plain numbers and a path, so the report and a notebook can both use it:
correct–next bars per object and condition (thesis Figures 10 and 12), correct–next curves
over the rotation angle (Figure 11), and accuracy per angle for several recognisers.
"""

from __future__ import annotations

from pathlib import Path
from typing import Mapping, Sequence

import numpy as np


def pyplot():
    import matplotlib
    matplotlib.use("Agg")          # files only; the machines running this have no display
    import matplotlib.pyplot as plt
    return plt


def save_png(fig, path: str | Path, tight: bool = True) -> Path:
    """Write ``fig`` as a PNG at ``path`` (folders made as needed) and release it."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, format="png", dpi=110, bbox_inches="tight" if tight else None)
    pyplot().close(fig)
    return path


def plot_correct_next_bars(objects: Sequence[str], conditions: Sequence[str],
                           panels: Mapping[str, np.ndarray], path: str | Path,
                           title: str) -> Path:
    """Grouped bars: one group per object, one bar per condition, one panel per recogniser.

    ``panels[label]`` is an (objects x conditions) array of correct–next values; bars above
    zero are correct recognitions (thesis Figures 10 and 12).
    """
    plt = pyplot()
    labels = list(panels)
    fig, axes = plt.subplots(len(labels), 1, figsize=(11, 3.6 * len(labels)), sharey=True,
                             squeeze=False)
    width = 0.8 / max(1, len(conditions))
    x = np.arange(len(objects))
    colours = plt.get_cmap("viridis")(np.linspace(0.1, 0.85, max(1, len(conditions))))
    for ax, label in zip(axes[:, 0], labels):
        values = np.asarray(panels[label], float)
        for j, cond in enumerate(conditions):
            ax.bar(x + (j - (len(conditions) - 1) / 2) * width, values[:, j], width,
                   label=cond, color=colours[j])
        ax.axhline(0, color="black", linewidth=0.8)
        ax.set_xticks(x, objects, rotation=20)
        ax.set_ylabel("correct – next")
        ax.set_title(f"{title}: {label}")
        ax.grid(axis="y", alpha=0.3)
    axes[0, 0].legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.0, 1.0))
    fig.tight_layout()
    return save_png(fig, path)


def plot_rotation_curves(objects: Sequence[str], angles: Sequence[int],
                         panels: Mapping[str, np.ndarray], path: str | Path,
                         title: str = "Correct – next after rotation") -> Path:
    """Correct–next over the rotation angle, one line per object (thesis Figure 11).

    ``panels[label]`` is an (objects x angles) array.
    """
    plt = pyplot()
    labels = list(panels)
    fig, axes = plt.subplots(1, len(labels), figsize=(5.2 * len(labels), 4.2), sharey=True,
                             squeeze=False)
    cmap = plt.get_cmap("tab10")
    for ax, label in zip(axes[0], labels):
        values = np.asarray(panels[label], float)
        for i, name in enumerate(objects):
            ax.plot(angles, values[i], marker="o", markersize=3, label=name, color=cmap(i % 10))
        ax.axhline(0, color="black", linewidth=0.8)
        ax.set_xticks(list(angles))
        ax.set_xlabel("rotation (degrees)")
        ax.set_title(label)
        ax.grid(alpha=0.3)
    axes[0, 0].set_ylabel("correct – next")
    axes[0, -1].legend(fontsize=7, loc="center left", bbox_to_anchor=(1.0, 0.5))
    fig.suptitle(title)
    fig.tight_layout()
    return save_png(fig, path)


def plot_accuracy_by_condition(conditions: Sequence[str], series: Mapping[str, Sequence[float]],
                               path: str | Path, title: str, xlabel: str,
                               goal: float | None = None) -> Path:
    """Accuracy (0..1) per condition, one line per recogniser; an optional goal line."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(7, 4))
    x = np.arange(len(conditions))
    for label, values in series.items():
        ax.plot(x, np.asarray(values, float) * 100, marker="o", label=label)
    if goal is not None:
        ax.axhline(goal * 100, color="grey", linestyle="--", linewidth=1,
                   label=f"goal {goal:.0%}")
    ax.set_xticks(x, list(conditions))
    ax.set_ylim(-3, 103)
    ax.set_ylabel("accuracy (%)")
    ax.set_xlabel(xlabel)
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    return save_png(fig, path)


def plot_grouped_accuracy(groups: Sequence[str], series: Mapping[str, Sequence[float]],
                          path: str | Path, title: str) -> Path:
    """Grouped bars: one group per label (e.g. ASR engine), one bar per measure (0..1)."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(max(5, 1.8 * len(groups) + 3), 3.8))
    x = np.arange(len(groups))
    width = 0.8 / max(1, len(series))
    for j, (label, values) in enumerate(series.items()):
        pos = x + (j - (len(series) - 1) / 2) * width
        bars = ax.bar(pos, np.asarray(values, float) * 100, width, label=label)
        for bar, v in zip(bars, values):
            ax.text(bar.get_x() + bar.get_width() / 2, bar.get_height() + 1, f"{v:.0%}",
                    ha="center", fontsize=7)
    ax.set_xticks(x, list(groups))
    ax.set_ylim(0, 112)
    ax.set_ylabel("accuracy (%)")
    ax.set_title(title)
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.0, 1.0))
    fig.tight_layout()
    return save_png(fig, path)
