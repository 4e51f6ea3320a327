"""Speech models on disk: list what is installed, download a Vosk model, check its layout.

Vosk models come from the official model site as zip files; ``download_model`` streams the
zip to a temporary file with a tqdm progress bar, checks it, and only then unpacks it into
models/ (an interrupted download leaves nothing behind). Nothing here runs at import or in a
constructor: the network is touched only by ``download_model``.
"""

from __future__ import annotations

import shutil
import tempfile
import zipfile
from dataclasses import dataclass
from pathlib import Path

from kille_voice import config
from kille_voice.asr.factory import vosk_cache_dir
from kille_voice.errors import ModelError

MODEL_SITE = "https://alphacephei.com/vosk/models"
DEFAULT_MODEL = "vosk-model-small-en-us-0.15"
MAX_DOWNLOAD_BYTES = 4_000_000_000

# What a Vosk model directory holds (the layout of the official models): path -> why.
REQUIRED = {
    "am/final.mdl": "the acoustic model",
    "conf/mfcc.conf": "the feature settings",
    "conf/model.conf": "the decoder settings",
}
# The decoding graph: a full HCLG.fst, or the small models' lookahead pair HCLr + Gr.
GRAPHS = (("graph/HCLG.fst",), ("graph/HCLr.fst", "graph/Gr.fst"))
OPTIONAL = {
    "graph/words.txt": "the word list (without it '[unk]' cannot be used)",
    "graph/phones/word_boundary.int": "word boundaries (needed for word times and confidences)",
    "ivector/final.ie": "the i-vector extractor (speaker adaptation)",
}


@dataclass(frozen=True)
class ModelReport:
    path: Path
    missing: tuple[str, ...]          # required parts that are absent: unusable
    absent_optional: tuple[str, ...]  # optional parts that are absent: works, with limits
    size_bytes: int

    @property
    def ok(self) -> bool:
        return not self.missing

    def lines(self) -> list[str]:
        if self.ok:
            head = f"{self.path}: a complete Vosk model ({self.size_bytes / 1e6:.0f} MB)."
        else:
            head = (f"{self.path}: not a usable Vosk model; missing "
                    + "; ".join(self.missing) + ".")
        return [head] + [f"  note: no {part}" for part in self.absent_optional]


def verify_model(path: str | Path) -> ModelReport:
    """Check a Vosk model directory's layout (it does not load the model)."""
    root = Path(path)
    if not root.is_dir():
        raise ModelError(f"{root} is not a directory; give the folder of an unpacked Vosk model.")
    missing = [f"{rel} ({why})" for rel, why in REQUIRED.items() if not (root / rel).is_file()]
    if not any(all((root / rel).is_file() for rel in graph) for graph in GRAPHS):
        missing.append("graph/HCLG.fst or graph/HCLr.fst + graph/Gr.fst (the decoding graph)")
    absent = [f"{rel}: {why}" for rel, why in OPTIONAL.items() if not (root / rel).is_file()]
    size = sum(p.stat().st_size for p in root.rglob("*") if p.is_file())
    return ModelReport(root, tuple(missing), tuple(absent), size)


def installed_models() -> list[tuple[str, Path]]:
    """(where, path) of every Vosk model in models/ and Vosk's cache, plus PocketSphinx's."""
    found: list[tuple[str, Path]] = []
    for where, root in (("models", config.models_dir()), ("vosk cache", vosk_cache_dir())):
        if root.is_dir():
            for candidate in sorted(root.iterdir()):
                if candidate.is_dir() and (candidate / "am" / "final.mdl").is_file():
                    found.append((where, candidate))
    try:
        import pocketsphinx  # lazy: heavy (the decoder's C library)

        found.append(("pocketsphinx", Path(pocketsphinx.get_model_path()) / "en-us"))
    except ImportError:
        pass
    return found


def download_model(name: str = DEFAULT_MODEL, dest: str | Path | None = None,
                   site: str = MODEL_SITE, progress: bool = True, timeout: float = 30.0) -> Path:
    """Fetch ``name``.zip from the model site, unpack it into ``dest`` (models/), verify it."""
    import requests  # lazy: heavy (only `models download` needs it)
    from tqdm import tqdm  # lazy: heavy (only `models download` needs it)

    if not name or "/" in name or name.startswith("."):
        raise ModelError(f"{name!r} is not a Vosk model name (e.g. {DEFAULT_MODEL}).")
    target_root = Path(dest) if dest is not None else config.models_dir()
    target = target_root / name
    if target.exists():
        report = verify_model(target)
        if report.ok:
            return target
        raise ModelError(f"{target} exists but is incomplete; remove it and download again.")
    url = f"{site.rstrip('/')}/{name}.zip"
    try:
        response = requests.get(url, stream=True, timeout=timeout)
    except requests.RequestException:
        raise ModelError(f"The Vosk model site ({site}) cannot be reached from this machine; "
                         f"download {name}.zip elsewhere, unpack it and pass --vosk-model DIR."
                         ) from None
    with response:
        if response.status_code == 404:
            raise ModelError(f"The model site has no model called {name}.")
        if response.status_code != 200:
            raise ModelError(f"The model site answered {response.status_code} for {url}.")
        total = int(response.headers.get("content-length") or 0)
        if total > MAX_DOWNLOAD_BYTES:
            raise ModelError(f"{name} is {total / 1e9:.1f} GB, more than the "
                             f"{MAX_DOWNLOAD_BYTES / 1e9:.0f} GB limit.")
        target_root.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryDirectory(dir=target_root, prefix=".download-") as tmp:
            archive = Path(tmp) / f"{name}.zip"
            received = 0
            try:
                with open(archive, "wb") as f, tqdm(total=total or None, unit="B",
                                                     unit_scale=True, desc=name,
                                                     disable=not progress) as bar:
                    for block in response.iter_content(chunk_size=1 << 16):
                        received += len(block)
                        if received > MAX_DOWNLOAD_BYTES:
                            raise ModelError(f"{name} is larger than the download limit.")
                        f.write(block)
                        bar.update(len(block))
            except requests.RequestException:
                raise ModelError(f"The download of {name} was interrupted; run it again.") from None
            _unpack(archive, Path(tmp) / "unpacked", name)
            unpacked = Path(tmp) / "unpacked" / name
            report = verify_model(unpacked)
            if not report.ok:
                raise ModelError(f"The downloaded {name} is incomplete: {report.missing[0]}.")
            shutil.move(str(unpacked), str(target))
    return target


def _unpack(archive: Path, into: Path, name: str) -> None:
    try:
        with zipfile.ZipFile(archive) as z:
            for member in z.namelist():
                # refuse absolute paths and ../ escapes before extracting anything
                parts = Path(member).parts
                if member.startswith("/") or ".." in parts or not parts or parts[0] != name:
                    raise ModelError(f"The archive for {name} holds an unexpected path "
                                     f"{member[:80]!r}; it was not unpacked.")
            z.extractall(into)
    except zipfile.BadZipFile:
        raise ModelError(f"The download of {name} is not a valid zip file.") from None
