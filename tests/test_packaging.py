"""A wheel of the project carries what it needs at run time outside a checkout."""

from __future__ import annotations

import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


@pytest.mark.slow
def test_the_wheel_carries_the_grammar_files(tmp_path):
    done = subprocess.run([sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", "-w",
                           str(tmp_path), str(ROOT)], capture_output=True, text=True,
                          timeout=600)
    assert done.returncode == 0, done.stderr[-2000:]
    (wheel,) = tmp_path.glob("kille_voice-*.whl")
    with zipfile.ZipFile(wheel) as z:
        packed = {Path(n).name: z.read(n) for n in z.namelist()
                  if n.startswith("kille_voice/grammars/")}
    shipped = {p.name: p.read_bytes() for p in (ROOT / "grammars").iterdir() if p.is_file()}
    assert packed == shipped
