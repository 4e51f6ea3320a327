"""Plots of relation samples, as thesis Figures 14-18 (for ``eval report``).

``plot_relation_samples`` draws a 3-D scatter of target - landmark vectors, one colour per
relation, with vertical drop-lines to the lowest y (the thesis's aid to reading depth on
paper); ``plot_relation_means`` the bar chart of mean x, y, z per relation (Figure 16);
``write_thesis_relation_figures`` writes all five figures for one sample set.

Axes: camera coordinates in mm, plotted with height (-y, up) as the vertical axis, so the
picture shows the scene as the camera sees it from above the table.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Sequence

import numpy as np

from kille_voice.eval.plots import pyplot, save_png

# The thesis's figure subsets (Figures 15, 17, 18).
LATERAL = ("to the left of", "to the right of")
DEPTH = ("in front of", "behind", "behind of")
PROXIMITY = ("near", "close to")


def _checked(X: Any, y: Sequence[str]) -> tuple[np.ndarray, np.ndarray]:
    X = np.asarray(X, dtype=float).reshape(-1, 3)
    y = np.asarray([str(v) for v in y], dtype=object)
    if len(X) != len(y):
        raise ValueError("X and y must have the same length")
    return X, y


def plot_relation_samples(X: Any, y: Sequence[str], path: str | Path,
                          relations: Sequence[str] | None = None,
                          title: str | None = None) -> Path:
    """Write a PNG 3-D scatter of the samples (optionally only ``relations``); returns path."""
    X, y = _checked(X, y)
    names = sorted(set(y)) if relations is None else [r for r in relations if r in set(y)]
    plt = pyplot()
    fig = plt.figure(figsize=(7.5, 6.0), dpi=110)
    ax = fig.add_subplot(projection="3d")
    colours = plt.get_cmap("tab10")
    floor = float(-X[:, 1].max()) if len(X) else 0.0
    for i, name in enumerate(names):
        rows = X[y == name]
        colour = colours(i % 10)
        ax.scatter(rows[:, 0], rows[:, 2], -rows[:, 1], color=colour, s=28, label=name,
                   depthshade=False)
        for x, dy, z in rows:
            ax.plot([x, x], [z, z], [floor, -dy], color=colour, linewidth=0.6, alpha=0.5)
    ax.scatter([0], [0], [0], marker="x", color="black", s=60, label="landmark")
    ax.set_xlabel("x (mm, camera's right)")
    ax.set_ylabel("z (mm, away from camera)")
    ax.set_zlabel("height (mm, -y)")
    ax.set_title(title or "Relation samples: target - landmark")
    ax.legend(loc="upper left", fontsize=8)
    fig.tight_layout()
    return save_png(fig, path, tight=False)


def plot_relation_means(X: Any, y: Sequence[str], path: str | Path,
                        title: str | None = None) -> Path:
    """Write a PNG bar chart of mean x, y and z per relation (thesis Figure 16)."""
    X, y = _checked(X, y)
    names = sorted(set(y))
    means = np.asarray([X[y == name].mean(axis=0) for name in names]).reshape(-1, 3)
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(8.0, 4.5), dpi=110)
    width = 0.27
    positions = np.arange(len(names))
    for k, axis in enumerate("xyz"):
        ax.bar(positions + (k - 1) * width, means[:, k], width, label=axis)
    ax.axhline(0, color="black", linewidth=0.8)
    ax.set_xticks(positions)
    ax.set_xticklabels(names, rotation=20, ha="right")
    ax.set_ylabel("mean (mm)")
    ax.set_title(title or "Average x, y and z per relation")
    ax.legend()
    fig.tight_layout()
    return save_png(fig, path, tight=False)


def write_thesis_relation_figures(X: Any, y: Sequence[str], directory: str | Path
                                  ) -> list[Path]:
    """Figures 14-18 for one sample set, as relations_*.png in ``directory``."""
    directory = Path(directory)
    return [
        plot_relation_samples(X, y, directory / "relations_all.png",
                              title="All relation samples (cf. thesis Figure 14)"),
        plot_relation_samples(X, y, directory / "relations_left_right.png", LATERAL,
                              "to the left of / to the right of (cf. Figure 15)"),
        plot_relation_means(X, y, directory / "relations_means.png",
                            "Average x, y and z per relation (cf. Figure 16)"),
        plot_relation_samples(X, y, directory / "relations_front_behind.png", DEPTH,
                              "in front of / behind (cf. Figure 17)"),
        plot_relation_samples(X, y, directory / "relations_near_close.png", PROXIMITY,
                              "near / close to (cf. Figure 18)"),
    ]
