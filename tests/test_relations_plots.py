"""The relation figures are real PNGs with the samples drawn in them."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from kille_voice.eval.relation_plots import plot_relation_samples, write_thesis_relation_figures
from kille_voice.eval.relations import read_relation_samples

TABLE25 = Path(__file__).parent / "data" / "table25_relation_samples.tsv"


def _coloured_pixels(path: Path) -> int:
    image = cv2.imread(str(path))
    assert image is not None and image.shape[0] > 300 and image.shape[1] > 300
    hsv = cv2.cvtColor(image, cv2.COLOR_BGR2HSV)
    return int((hsv[..., 1] > 100).sum())


def test_scatter_of_table25(tmp_path):
    samples = read_relation_samples(TABLE25)
    X = np.array([v for _, v in samples])
    y = [r for r, _ in samples]
    empty = plot_relation_samples(X[:0], [], tmp_path / "empty.png")
    full = plot_relation_samples(X, y, tmp_path / "all.png")
    # Coloured markers appear only where there are samples.
    assert _coloured_pixels(full) > _coloured_pixels(empty) + 200


def test_all_five_figures(tmp_path):
    samples = read_relation_samples(TABLE25)
    paths = write_thesis_relation_figures([v for _, v in samples], [r for r, _ in samples],
                                          tmp_path / "figs")
    assert len(paths) == 5
    for path in paths:
        assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
